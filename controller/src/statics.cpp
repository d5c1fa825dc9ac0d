#include <omniloc/controller/statics.h>

#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

WheelLoads wheelNormalLoads(const std::vector<data::WheelGeometry>& wheels, const Suspension& s) {
  if (wheels.size() != 4)
    throw std::invalid_argument(
        fmt::format("wheelNormalLoads: needs 4 wheels, got {}", wheels.size()));
  if (!std::isfinite(s.weight_N) || !(s.weight_N > 0))
    throw std::invalid_argument(
        fmt::format("wheelNormalLoads: weight must be > 0, got {}", s.weight_N));
  if (!s.p_com_body_m.allFinite() || !s.floor_height_m.allFinite())
    throw std::invalid_argument("wheelNormalLoads: centre of mass or floor heights not finite");
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(s.stiffness_Npm(i)) || !(s.stiffness_Npm(i) > 0))
      throw std::invalid_argument(
          fmt::format("wheelNormalLoads: stiffness of wheel {} must be > 0, got {}", i + 1,
                      s.stiffness_Npm(i)));
  Eigen::Matrix<double, 4, 3> G;  // rows [1, x_i, y_i]
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = wheels[static_cast<size_t>(i)].p_body_m;
    G.row(i) << 1.0, p.x(), p.y();
  }
  const Eigen::Vector3d Wc(s.weight_N, s.weight_N * s.p_com_body_m.x(),
                           s.weight_N * s.p_com_body_m.y());
  // Four contacts: G^T K (h - G u) = W c  ->  (G^T K G) u = G^T K h - W c.
  const Eigen::Matrix<double, 3, 4> GtK = G.transpose() * s.stiffness_Npm.asDiagonal();
  const Eigen::Matrix3d A = GtK * G;
  const Eigen::Vector3d u = A.fullPivLu().solve(GtK * s.floor_height_m - Wc);
  WheelLoads out;
  out.normal_N = s.stiffness_Npm.cwiseProduct(s.floor_height_m - G * u);
  Eigen::Index lifted;
  if (out.normal_N.minCoeff(&lifted) >= 0) return out;
  // Wheel `lifted` leaves the floor; the other three carry W: G_a^T N_a = W c.
  Eigen::Matrix3d Ga;
  Eigen::Vector3d ka, ha;
  for (int i = 0, k = 0; i < 4; ++i) {
    if (i == lifted) continue;
    Ga.row(k) = G.row(i);
    ka(k) = s.stiffness_Npm(i);
    ha(k++) = s.floor_height_m(i);
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(Ga.transpose());
  if (!lu.isInvertible())
    throw std::invalid_argument("wheelNormalLoads: three remaining wheels are collinear");
  const Eigen::Vector3d Na = lu.solve(Wc);
  if (Na.minCoeff() < 0)
    throw std::invalid_argument(
        fmt::format("wheelNormalLoads: platform tips: centre of mass ({}, {}) outside the supports",
                    s.p_com_body_m.x(), s.p_com_body_m.y()));
  // Consistency: the lifted wheel's floor lies below the chassis plane of the three springs.
  const Eigen::Vector3d u3 = Ga.fullPivLu().solve(ha - Na.cwiseQuotient(ka));
  if (s.floor_height_m(lifted) - G.row(lifted).dot(u3) > 1e-12)
    throw std::logic_error("wheelNormalLoads: inconsistent contact set");
  for (int i = 0, k = 0; i < 4; ++i) out.normal_N(i) = (i == lifted) ? 0.0 : Na(k++);
  out.lifted_wheel = static_cast<int>(lifted);
  return out;
}

}  // namespace omniloc::controller
