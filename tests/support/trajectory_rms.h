#pragma once
// Position rms of an estimate against a reference trajectory interpolated at its times.

#include <omniloc/data/trajectory.h>

#include <cmath>
#include <cstddef>

namespace omniloc::test {

struct PositionRms {
  double rms_m = 0;
  size_t n = 0;  // estimate poses inside the reference's time span
};

inline PositionRms positionRms(const data::Trajectory& reference, const data::Trajectory& estimate) {
  double se = 0;
  size_t n = 0;
  for (size_t k = 0; k < estimate.size(); ++k) {
    mrpt::math::TPose2D c;
    if (!data::interpolate(reference, estimate.t_s[k], c)) continue;
    se += std::pow(c.x - estimate.T_world_body[k].x, 2) + std::pow(c.y - estimate.T_world_body[k].y, 2), ++n;
  }
  return {n ? std::sqrt(se / static_cast<double>(n)) : 0.0, n};
}

}  // namespace omniloc::test
