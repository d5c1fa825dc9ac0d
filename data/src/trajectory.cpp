#include <omniloc/data/trajectory.h>

#include <omniloc/data/error.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <fmt/os.h>
#include <mrpt/math/wrap2pi.h>

#include "csv.h"

namespace omniloc::data {

bool interpolate(const Trajectory& trajectory, double t_s, mrpt::math::TPose2D& pose) {
  const std::vector<double>& t = trajectory.t_s;
  if (t.empty() || t_s < t.front() || t_s > t.back()) return false;
  auto it = std::lower_bound(t.begin(), t.end(), t_s);
  const size_t j = static_cast<size_t>(it - t.begin());
  if (t[j] == t_s) {
    pose = trajectory.T_world_body[j];
    return true;
  }
  const mrpt::math::TPose2D& a = trajectory.T_world_body[j - 1];
  const mrpt::math::TPose2D& b = trajectory.T_world_body[j];
  const double u = (t_s - t[j - 1]) / (t[j] - t[j - 1]);
  pose.x = a.x + u * (b.x - a.x);
  pose.y = a.y + u * (b.y - a.y);
  pose.phi = a.phi + u * mrpt::math::wrapToPi(b.phi - a.phi);
  return true;
}

Trajectory readTum(const std::filesystem::path& path) {
  static const char* kNames[8] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  detail::LineReader reader(path);
  Trajectory traj;
  std::string_view line;
  while (reader.next(line)) {
    if (line.empty() || line.front() == '#') continue;
    std::vector<std::string_view> f = detail::splitFields(line, ' ');
    if (f.size() != 8)
      reader.fail("", fmt::format("expected 8 fields (t x y z qx qy qz qw), got {}", f.size()));
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = reader.parseDouble(f[static_cast<size_t>(i)], kNames[i]);
    const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
    if (std::abs(norm - 1.0) > 1e-3)
      reader.fail("qw", fmt::format("quaternion is not of unit norm (|q| = {:.6f})", norm));
    if (!traj.empty() && !(v[0] > traj.t_s.back()))
      reader.fail("t", fmt::format("time does not increase ({} after {})", v[0], traj.t_s.back()));
    const double qx = v[4] / norm, qy = v[5] / norm, qz = v[6] / norm, qw = v[7] / norm;
    const double yaw = std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
    traj.push_back(v[0], mrpt::math::TPose2D(v[1], v[2], yaw));
  }
  return traj;
}

void writeTum(const Trajectory& trajectory, const std::filesystem::path& path) {
  auto out = fmt::output_file(path.string());
  out.print("# t x y z qx qy qz qw\n");
  for (size_t k = 0; k < trajectory.size(); ++k) {
    const mrpt::math::TPose2D& p = trajectory.T_world_body[k];
    out.print("{:.6f} {:.9f} {:.9f} 0 0 0 {:.12f} {:.12f}\n", trajectory.t_s[k], p.x, p.y,
              std::sin(0.5 * p.phi), std::cos(0.5 * p.phi));
  }
}

}  // namespace omniloc::data
