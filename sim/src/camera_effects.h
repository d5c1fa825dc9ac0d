#pragma once
// The render::CameraEffects of a scenario's camera (CameraSimParams): one place for writeVideo,
// renderSimFrame and the closed loop.
#include <omniloc/render/camera_render.h>
#include <omniloc/sim/simulator.h>

namespace omniloc::sim {

inline render::CameraEffects cameraEffects(const CameraSimParams& camera) {
  render::CameraEffects fx;
  fx.reflections_world = camera.reflections_world;
  fx.noise_sigma = camera.noise_sigma;
  fx.led_peak = camera.led_peak_dn;
  fx.spot_sigma_px = camera.spot_sigma_px;
  fx.blooming = camera.blooming;
  fx.vignetting = camera.vignetting;
  fx.gain = camera.gain;
  fx.sixteen_bit = camera.bit_depth == 16;
  return fx;
}

}  // namespace omniloc::sim
