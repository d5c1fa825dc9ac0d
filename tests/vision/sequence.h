#pragma once
// Rendered LED sequences with known truth for the tracker tests (fixed seeds).

#include <omniloc/render/camera_render.h>

#include <cmath>

namespace omniloc::test {

constexpr double kLedHeight = 0.3;

inline data::Platform ledPlatform() {
  data::Platform p;
  p.led_positions_body_m = render::defaultLedPositions();
  p.led_height_m = kLedHeight;
  return p;
}

// A smooth figure-of-eight with turning: up to ~0.6 m/s and ~1.6 rad/s.
inline mrpt::math::TPose2D truthAt(double t) {
  return {0.55 * std::sin(2 * M_PI * t / 9.0), 0.4 * std::sin(2 * M_PI * t / 4.5 + 0.3),
          std::remainder(1.2 * std::sin(2 * M_PI * t / 7.0) + 0.25 * t, 2 * M_PI)};
}

// Scene of the frame captured at t (exposure_s centred on t).
inline render::FrameScene sceneAt(double t, double exposure_s = 0.008) {
  render::FrameScene s;
  s.T_world_body_exposure = {truthAt(t - exposure_s / 2), truthAt(t), truthAt(t + exposure_s / 2)};
  return s;
}

}  // namespace omniloc::test
