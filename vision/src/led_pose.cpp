#include <omniloc/vision/led_pose.h>
#include <omniloc/core/se2.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

namespace omniloc::vision {

PlaneCamera::PlaneCamera(const data::CameraModel& camera, double plane_height_m)
    : camera_(camera), plane_height_m_(plane_height_m) {
  const Eigen::Isometry3d T_world_camera = camera.T_camera_world.inverse();
  R_world_camera_ = T_world_camera.linear();
  p_world_camera_ = T_world_camera.translation();
  const double depth = std::abs(p_world_camera_.z() - plane_height_m);
  metres_per_px_ = depth / camera.camera_matrix(0, 0);
  if (!(depth > 0)) throw std::invalid_argument("PlaneCamera: camera centre lies on the LED plane");
}

// Distortion (OpenCV k1 k2 p1 p2 k3) of normalised coordinates and its Jacobian.
static Eigen::Vector2d distort(const Eigen::Matrix<double, 5, 1>& d, const Eigen::Vector2d& p,
                               Eigen::Matrix2d* J) {
  const double x = p.x(), y = p.y(), r2 = x * x + y * y;
  const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double dradial_dr2 = d[0] + r2 * (2 * d[1] + 3 * r2 * d[4]);
  if (J) {
    (*J)(0, 0) = radial + x * dradial_dr2 * 2 * x + 2 * d[2] * y + d[3] * 6 * x;
    (*J)(0, 1) = x * dradial_dr2 * 2 * y + 2 * d[2] * x + d[3] * 2 * y;
    (*J)(1, 0) = y * dradial_dr2 * 2 * x + d[2] * 2 * x + 2 * d[3] * y;
    (*J)(1, 1) = radial + y * dradial_dr2 * 2 * y + d[2] * 6 * y + 2 * d[3] * x;
  }
  return {x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x),
          y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y};
}

std::optional<Eigen::Vector2d> PlaneCamera::undistort(const Eigen::Vector2d& px,
                                                      Eigen::Matrix2d* J_xn_px) const {
  const Eigen::Matrix3d& K = camera_.camera_matrix;
  const double yd = (px.y() - K(1, 2)) / K(1, 1);
  const double xd = (px.x() - K(0, 2) - K(0, 1) * yd) / K(0, 0);
  const Eigen::Vector2d target(xd, yd);
  Eigen::Vector2d x = target;
  Eigen::Matrix2d J;
  bool converged = false;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d e = distort(camera_.distortion, x, &J) - target;
    if (e.norm() < 1e-15) {
      converged = true;
      break;
    }
    x -= J.partialPivLu().solve(e);
  }
  if (!converged) {
    const Eigen::Vector2d e = distort(camera_.distortion, x, &J) - target;
    if (!(e.norm() < 1e-12)) return std::nullopt;
  }
  if (J_xn_px) {
    distort(camera_.distortion, x, &J);
    Eigen::Matrix2d J_xd_px;
    J_xd_px << 1 / K(0, 0), -K(0, 1) / (K(0, 0) * K(1, 1)), 0, 1 / K(1, 1);
    *J_xn_px = J.inverse() * J_xd_px;
  }
  return x;
}

std::optional<Eigen::Vector2d> PlaneCamera::pixelToPlane(const Eigen::Vector2d& px,
                                                         Eigen::Matrix2d* J_q_px) const {
  Eigen::Matrix2d J_xn_px;
  const std::optional<Eigen::Vector2d> xn = undistort(px, J_q_px ? &J_xn_px : nullptr);
  if (!xn) return std::nullopt;
  const Eigen::Vector3d d = R_world_camera_ * Eigen::Vector3d(xn->x(), xn->y(), 1.0);
  const double s = (plane_height_m_ - p_world_camera_.z()) / d.z();
  if (!(s > 0)) return std::nullopt;
  if (J_q_px) {
    // q = c + s(x) d(x): dq/dxn = s R[0:2, 0:2] + d_xy ds/dxn, ds/dxn = -s / d_z R[2, 0:2].
    const Eigen::Matrix<double, 2, 2> J_q_xn =
        s * R_world_camera_.topLeftCorner<2, 2>() -
        d.head<2>() * (s / d.z()) * R_world_camera_.block<1, 2>(2, 0);
    *J_q_px = J_q_xn * J_xn_px;
  }
  return Eigen::Vector2d(p_world_camera_.x() + s * d.x(), p_world_camera_.y() + s * d.y());
}

std::optional<Eigen::Vector2d> PlaneCamera::planeToPixel(const Eigen::Vector2d& q) const {
  const Eigen::Vector3d p_camera = camera_.T_camera_world * Eigen::Vector3d(q.x(), q.y(), plane_height_m_);
  if (!(p_camera.z() > 0)) return std::nullopt;
  const Eigen::Vector2d xd =
      distort(camera_.distortion, Eigen::Vector2d(p_camera.x() / p_camera.z(), p_camera.y() / p_camera.z()), nullptr);
  const Eigen::Matrix3d& K = camera_.camera_matrix;
  return Eigen::Vector2d(K(0, 0) * xd.x() + K(0, 1) * xd.y() + K(0, 2), K(1, 1) * xd.y() + K(1, 2));
}

std::optional<PoseFit> fitPose(Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>> P,
                               const std::vector<LedObservation>& obs, double extra_sigma_m,
                               const Eigen::Vector3d& v_world) {
  if (obs.size() < 2) return std::nullopt;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (obs[i].led < 0 || obs[i].led >= P.rows()) return std::nullopt;
    for (size_t j = i + 1; j < obs.size(); ++j)
      if (obs[i].led == obs[j].led) return std::nullopt;
  }
  // Observations moved back to the frame time's translation; the rotation offset omega dt_i
  // stays in the model (R(phi + a_i)).
  std::vector<Eigen::Vector2d> q_obs;
  std::vector<double> a;
  for (const LedObservation& o : obs) {
    q_obs.push_back(o.q_world - v_world.head<2>() * o.dt_s);
    a.push_back(v_world.z() * o.dt_s);
  }
  std::vector<Eigen::Matrix2d> W;
  for (const LedObservation& o : obs)
    W.push_back((o.covariance_m2 + extra_sigma_m * extra_sigma_m * Eigen::Matrix2d::Identity()).inverse());
  // Weighted Procrustes start with scalar weights.
  double sw = 0;
  Eigen::Vector2d pm = Eigen::Vector2d::Zero(), qm = Eigen::Vector2d::Zero();
  std::vector<double> w;
  for (size_t i = 0; i < obs.size(); ++i) {
    w.push_back(W[i].trace() / 2);
    sw += w.back();
    pm += w.back() * P.row(obs[i].led).transpose();
    qm += w.back() * q_obs[i];
  }
  pm /= sw, qm /= sw;
  double sc = 0, ss = 0;
  for (size_t i = 0; i < obs.size(); ++i) {
    const Eigen::Vector2d p = P.row(obs[i].led).transpose() - pm, q = q_obs[i] - qm;
    sc += w[i] * p.dot(q);
    ss += w[i] * (p.x() * q.y() - p.y() * q.x());
  }
  double phi = std::atan2(ss, sc);
  Eigen::Vector2d t = qm - Eigen::Rotation2Dd(phi) * pm;
  // Gauss-Newton on (x, y, phi); linearise() fills the information H, gradient g and chi2 at
  // (t, phi), the last call at the optimum.
  Eigen::Matrix3d H;
  Eigen::Vector3d g;
  double chi2 = 0;
  auto linearise = [&]() {
    H.setZero();
    g.setZero();
    chi2 = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      const Eigen::Matrix2d R = Eigen::Rotation2Dd(phi + a[i]).toRotationMatrix();
      Eigen::Matrix2d dR;
      dR << -R(1, 0), -R(0, 0), R(0, 0), -R(1, 0);  // dR/dphi = R [0 -1; 1 0]
      const Eigen::Vector2d p = P.row(obs[i].led).transpose();
      const Eigen::Vector2d r = t + R * p - q_obs[i];
      Eigen::Matrix<double, 2, 3> J;
      J << 1, 0, (dR * p).x(), 0, 1, (dR * p).y();
      H += J.transpose() * W[i] * J;
      g += J.transpose() * W[i] * r;
      chi2 += r.dot(W[i] * r);
    }
  };
  for (int it = 0; it < 10; ++it) {
    linearise();
    const Eigen::Vector3d step = -H.ldlt().solve(g);
    t += step.head<2>();
    phi += step.z();
    if (step.norm() < 1e-13) break;
  }
  linearise();  // residual and information at the optimum
  PoseFit fit;
  fit.T_world_body = mrpt::math::TPose2D(t.x(), t.y(), se2::wrapToPi(phi));
  fit.covariance = H.inverse();
  fit.chi2 = chi2;
  if (!fit.covariance.allFinite()) return std::nullopt;
  return fit;
}

}  // namespace omniloc::vision
