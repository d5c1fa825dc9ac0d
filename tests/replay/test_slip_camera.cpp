// Slipping wheel from the camera twist (replay/slip_camera.h) on synthetic rigid motion.
#include <omniloc/odometry/integrator.h>
#include <omniloc/replay/slip_camera.h>

#include <random>

#include <gtest/gtest.h>

namespace omniloc {
namespace {

struct Synthetic {
  data::Platform platform;
  odometry::DecodedEncoders decoded;
  data::Trajectory camera;
};

// Constant body twist v for 3 s: encoders at 200 Hz, camera at 30 Hz with noise (sigma 0.3 mm,
// 0.3 mrad); wheel `slip_wheel` (0-based, -1 = none) gains `slip_rad` spread over [1.0, 1.3] s.
Synthetic makeSynthetic(int slip_wheel, double slip_rad, uint32_t seed) {
  Synthetic s;
  s.platform.wheel_radius_m = 0.1;
  s.platform.half_base_m = 0.25;
  s.platform.encoder_counts_per_rev = 2048;
  s.platform.gear_ratio = 20;
  const Eigen::MatrixX3d J = data::wheelJacobian(s.platform.layout());
  const Eigen::Vector3d v(0.3, 0.1, 0.2);
  const size_t K = 601;
  s.decoded.dtheta = Eigen::MatrixXd::Zero(4, static_cast<Eigen::Index>(K));
  s.decoded.excluded.assign(K, 0);
  Eigen::VectorXd prev = Eigen::VectorXd::Zero(4);
  auto slip = [&](double t) { return std::clamp((t - 1.0) / 0.3, 0.0, 1.0) * slip_rad; };
  for (size_t k = 0; k < K; ++k) {
    const double t = 0.005 * static_cast<double>(k);
    s.decoded.t_s.push_back(t);
    Eigen::VectorXd th = J * (t * v);
    if (slip_wheel >= 0) th(slip_wheel) += slip(t);
    if (k) s.decoded.dtheta.col(static_cast<Eigen::Index>(k)) = th - prev;
    prev = th;
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 3e-4);
  for (int f = 0; f <= 90; ++f) {
    const double t = f / 30.0;
    mrpt::math::TPose2D p = odometry::composeArc({0, 0, 0}, t * v);
    p.x += n(rng), p.y += n(rng), p.phi += n(rng);
    s.camera.push_back(t, p);
  }
  return s;
}

TEST(SlipCamera, NamesEachWheelOfASingleWheelSlip) {
  replay::CameraSlipOptions o;
  o.radius_sigma = 1e-3;
  for (int h = 0; h < 4; ++h) {
    const Synthetic s = makeSynthetic(h, 0.05, 10 + h);  // 5 mm of slip at r = 0.1 m
    const std::vector<double> p = replay::cameraWheelProbability(s.decoded, s.platform, s.camera, 0.9, 1.4, o);
    ASSERT_EQ(p.size(), 4u);
    EXPECT_NEAR(p[0] + p[1] + p[2] + p[3], 1.0, 1e-12);
    EXPECT_GT(p[static_cast<size_t>(h)], 0.99) << "wheel " << h + 1;
    // identifySlipWheels overrides the history's wrong wheel.
    odometry::SlipInterval iv;
    iv.t_start_s = 1.0, iv.t_end_s = 1.3, iv.wheel = (h + 1) % 4, iv.confidence = 1.0;
    iv.wheel_probability.assign(4, 0.0);
    iv.wheel_probability[static_cast<size_t>(iv.wheel)] = 1.0;
    std::vector<odometry::SlipInterval> slips{iv};
    const replay::CameraSlipStats st = replay::identifySlipWheels(s.decoded, s.platform, s.camera, o, slips);
    EXPECT_EQ(st.identified, 1u);
    EXPECT_EQ(st.changed, 1u);
    EXPECT_EQ(slips[0].wheel, h);
    EXPECT_GT(slips[0].confidence, 0.99);
  }
}

TEST(SlipCamera, NoSlipGivesNoClearWheelAndGapsFallBack) {
  replay::CameraSlipOptions o;
  o.radius_sigma = 1e-3;
  const Synthetic s = makeSynthetic(-1, 0.0, 3);
  const std::vector<double> p = replay::cameraWheelProbability(s.decoded, s.platform, s.camera, 0.9, 1.4, o);
  ASSERT_EQ(p.size(), 4u);
  for (double v : p) EXPECT_LT(v, 0.6);  // rigid motion: no hypothesis stands out
  // Outside the camera's span: no evidence, the interval keeps its wheel.
  EXPECT_TRUE(replay::cameraWheelProbability(s.decoded, s.platform, s.camera, 2.9, 3.2, o).empty());
  Synthetic gap = makeSynthetic(2, 0.05, 4);
  data::Trajectory holed;
  for (size_t k = 0; k < gap.camera.size(); ++k)
    if (gap.camera.t_s[k] < 0.8 || gap.camera.t_s[k] > 1.1) holed.push_back(gap.camera.t_s[k], gap.camera.T_world_body[k]);
  odometry::SlipInterval iv;
  iv.t_start_s = 1.0, iv.t_end_s = 1.3, iv.wheel = 1, iv.wheel_probability = {0, 1, 0, 0};
  std::vector<odometry::SlipInterval> slips{iv};
  const replay::CameraSlipStats st = replay::identifySlipWheels(gap.decoded, gap.platform, holed, o, slips);
  EXPECT_EQ(st.without_camera, 1u);
  EXPECT_EQ(slips[0].wheel, 1);
}

}  // namespace
}  // namespace omniloc
