#pragma once
// Simulated recording for the fusion tests: slip_sim.h encoders (100 Hz, two slip events) and
// noisy 30 Hz camera poses of the true trajectory, shifted onto the encoder clock, with a
// dropout and a few gross outliers.

#include <omniloc/data/trajectory.h>
#include <omniloc/fusion/online_estimator.h>
#include <omniloc/odometry/odometry.h>
#include <support/slip_sim.h>

#include <cmath>
#include <random>
#include <vector>

namespace omniloc::test {

struct FusedSim {
  SimLog sim;
  data::Platform platform;        // calibrated (actual radii) or nominal
  odometry::OdometryResult odo;
  std::vector<fusion::OdometryIncrement> increments;
  data::Trajectory camera;        // encoder clock, noisy, with outliers
  std::vector<bool> outlier;      // per camera pose
  Eigen::Matrix3d R;              // camera noise covariance (true and assumed)
};

struct FusedSimOptions {
  unsigned seed = 1;
  double duration_s = 30.0;
  bool calibrated = true;             // odometry with the actual radii (else nominal, 1 % off)
  double sigma_xy_m = 2e-3, sigma_phi_rad = 5e-3;
  double dropout_start_s = 12.0, dropout_end_s = 14.0;
  int outlier_every = 40;             // every n-th frame displaced by 0.3 m; 0 = none
  double camera_offset_s = 0.037;     // t_encoder = t_camera + offset
};

inline FusedSim makeFusedSim(const FusedSimOptions& o) {
  FusedSim f;
  SimOptions so;
  so.duration_s = o.duration_s;
  so.seed = o.seed;
  so.slips = {{5.0, 5.4, 1, 1.0, 25.0}, {20.0, 20.6, 3, 0.3, 0.0}};
  const data::Platform nominal = simPlatform();
  f.sim = simulate(nominal, so);
  f.platform = nominal;
  if (o.calibrated) {
    f.platform.wheels = nominal.layout();
    for (size_t i = 0; i < f.platform.wheels.size(); ++i) f.platform.wheels[i].radius_m = f.sim.radius_m[i];
  }
  f.odo = odometry::robustOdometry(f.platform, f.sim.log);
  fusion::IncrementOptions io;
  if (!o.calibrated) io.radius_sigma = 0.01;
  f.increments = fusion::odometryIncrements(f.platform, f.odo, io);
  std::mt19937 rng(o.seed + 1000);
  std::normal_distribution<double> N(0.0, 1.0);
  f.R = Eigen::Vector3d(o.sigma_xy_m * o.sigma_xy_m, o.sigma_xy_m * o.sigma_xy_m,
                        o.sigma_phi_rad * o.sigma_phi_rad).asDiagonal();
  int k = 0;
  for (double t_camera = 0.011;; t_camera += 1.0 / 30.0, ++k) {
    const double t = t_camera + o.camera_offset_s;  // onto the encoder clock
    mrpt::math::TPose2D p;
    if (!data::interpolate(f.sim.truth, t, p)) break;
    if (t >= o.dropout_start_s && t < o.dropout_end_s) continue;
    p.x += o.sigma_xy_m * N(rng);
    p.y += o.sigma_xy_m * N(rng);
    p.phi += o.sigma_phi_rad * N(rng);
    const bool bad = o.outlier_every > 0 && k % o.outlier_every == o.outlier_every - 1;
    if (bad) p.x += 0.3;
    f.camera.push_back(t, p);
    f.outlier.push_back(bad);
  }
  return f;
}

inline data::Trajectory inliers(const FusedSim& f) {
  data::Trajectory t;
  for (size_t i = 0; i < f.camera.size(); ++i)
    if (!f.outlier[i]) t.push_back(f.camera.t_s[i], f.camera.T_world_body[i]);
  return t;
}

}  // namespace omniloc::test
