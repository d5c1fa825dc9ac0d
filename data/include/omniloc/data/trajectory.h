#pragma once
// Planar trajectories T_world_body(t) and the TUM format (`t x y z qx qy qz qw`, one pose a
// line, '#' comments). Poses are SE(2) (x, y, phi); TUM z is written 0 and read back ignored,
// heading is the yaw of the quaternion.

#include <filesystem>
#include <vector>

#include <mrpt/math/TPose2D.h>

namespace omniloc::data {

struct Trajectory {
  std::vector<double> t_s;                         // strictly increasing, one clock
  std::vector<mrpt::math::TPose2D> T_world_body;   // x, y [m], phi [rad]

  size_t size() const { return t_s.size(); }
  bool empty() const { return t_s.empty(); }
  void push_back(double t, const mrpt::math::TPose2D& pose) {
    t_s.push_back(t);
    T_world_body.push_back(pose);
  }
};

// Pose at time t by linear interpolation of translation and (shortest-arc) heading between
// the bracketing samples; false when t lies outside [t_s.front(), t_s.back()].
bool interpolate(const Trajectory& trajectory, double t_s, mrpt::math::TPose2D& pose);

// Throws InputError (file:line: field: reason): wrong field count, non-numeric or non-finite
// values, time not increasing, quaternion not of unit norm.
Trajectory readTum(const std::filesystem::path& path);
void writeTum(const Trajectory& trajectory, const std::filesystem::path& path);

}  // namespace omniloc::data
