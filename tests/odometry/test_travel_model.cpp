// The wheel-travel model (travel_model.h): identity without terms, reverse radii on negative
// increments only, motion terms scaling the least-squares twist by S while leaving the slip
// residual alone, and decodeEncoders / deadReckon applying it like the streaming form.

#include <omniloc/data/calibration.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/travel_model.h>

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace omniloc::odometry {
namespace {

data::Platform omni4() { return data::optiOdomPlatform({"omni4", {0.2, 0.2}, {0.06, 0.061, 0.059, 0.0605}}); }

data::Platform withTerms(const data::Platform& p, bool reverse, bool motion) {
  data::Calibration c;
  for (const auto& w : p.layout()) c.wheel_radii_m.push_back(w.radius_m);
  c.half_base_m = p.half_base_m;
  if (reverse) c.wheel_radii_reverse_m = {0.031, 0.0300, 0.0296, 0.0310};
  c.reference_offset_m = Eigen::Vector2d(0.01, -0.02);
  if (motion) {
    data::MotionTerms m;
    m.translation_while_rotating = -0.06;
    m.rotation_while_translating = -0.03;
    m.rotation_anisotropy = 0.012;
    c.motion = m;
  }
  return data::applyCalibration(p, c);
}

Eigen::VectorXd randomIncrement(std::mt19937& rng, const Eigen::MatrixX3d& J) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d xi(0.002 * n(rng), 0.002 * n(rng), 0.01 * n(rng));
  Eigen::VectorXd d = J * xi;
  for (int i = 0; i < d.size(); ++i) d(i) += 1e-3 * n(rng);  // some residual
  return d;
}

TEST(TravelModel, RigidPlatformIsIdentity) {
  const data::Platform p = omni4();
  EXPECT_FALSE(p.hasTravelModel());
  TravelModel m(p);
  EXPECT_FALSE(m.active());
  Eigen::VectorXd d(4);
  d << 0.1, -0.2, 0.3, -0.4;
  const Eigen::VectorXd before = d;
  m.apply(0.01, d.data());
  EXPECT_EQ(d, before);
}

TEST(TravelModel, ReverseRadiusScalesNegativeIncrementsOnly) {
  const data::Platform p = withTerms(omni4(), true, false);
  TravelModel m(p);
  ASSERT_TRUE(m.active());
  Eigen::VectorXd d(4);
  d << 0.1, -0.2, 0.3, -0.4;
  const Eigen::VectorXd before = d;
  m.apply(0.01, d.data());
  const auto wheels = p.layout();
  for (int i = 0; i < 4; ++i) {
    const double f = before(i) < 0 ? wheels[static_cast<size_t>(i)].radius_reverse_m / wheels[static_cast<size_t>(i)].radius_m : 1.0;
    EXPECT_DOUBLE_EQ(d(i), before(i) * f) << "wheel " << i + 1;
  }
}

// J^+ out = S J^+ in with S from the features of the wheel-centre twist, residual unchanged.
TEST(TravelModel, MotionTermsScaleTheTwistAndKeepTheResidual) {
  const data::Platform p = withTerms(omni4(), false, true);
  TravelModel m(p);
  const LeastSquaresKinematics kin(p.layout());
  MotionFeatureFilter filter(p.motion);
  std::mt19937 rng(7);
  for (int k = 0; k < 200; ++k) {
    Eigen::VectorXd d = randomIncrement(rng, kin.J_wheels_twist());
    const Eigen::VectorXd in = d;
    m.apply(0.01, d.data());
    const Eigen::Vector3d xi = kin.bodyIncrement(in);
    const MotionFeatures f = filter.update(0.01, xi);
    const Eigen::Vector3d s(1 + p.motion.translation_while_rotating * f.h_w, 1 + p.motion.translation_while_rotating * f.h_w,
                            1 + (p.motion.rotation_while_translating + p.motion.rotation_anisotropy * f.c2) * f.h_v);
    EXPECT_LT((kin.bodyIncrement(d) - s.cwiseProduct(xi)).norm(), 1e-15);
    EXPECT_LT((kin.residual(d) - kin.residual(in)).norm(), 1e-15);
  }
}

// The features use the wheel-centre twist: a turn in place about the wheel centre has no
// translation there, though the reference point (offset) moves.
TEST(TravelModel, FeaturesAreOfTheWheelCentre) {
  data::MotionTerms t;
  t.wheel_centre_body_m = Eigen::Vector2d(0.05, 0.02);
  MotionFeatureFilter f(t);
  MotionFeatures last;
  // Reference-point twist of a pure rotation w about the centre c: v = -w x c.
  const double w = 0.5 * 0.01;
  for (int k = 0; k < 500; ++k) last = f.update(0.01, Eigen::Vector3d(w * 0.02, -w * 0.05, w));
  EXPECT_LT(last.h_v, 1e-12);
  EXPECT_NEAR(last.h_w, std::tanh(0.5 / t.omega0_rad_s), 1e-9);
}

// decodeEncoders and deadReckon apply the model exactly as the streaming form does.
TEST(TravelModel, DecoderAndDeadReckoningApplyIt) {
  const data::Platform p = withTerms(omni4(), true, true);
  data::EncoderLog log;
  log.wheel_count = 4;
  std::mt19937 rng(11);
  std::vector<int64_t> counts(4, 0);
  const LeastSquaresKinematics kin(p.layout());
  for (int k = 0; k < 300; ++k) {
    log.t_encoder_s.push_back(0.01 * k);
    if (k > 0) {
      const Eigen::VectorXd d = randomIncrement(rng, kin.J_wheels_twist());
      for (int i = 0; i < 4; ++i) counts[static_cast<size_t>(i)] += static_cast<int64_t>(std::lround(d(i) / p.radPerCount()));
    }
    for (int64_t c : counts) log.ticks.push_back(c);
  }
  Eigen::MatrixXd raw = wheelIncrements(log, p);
  TravelModel m(p);
  m.applyAll(log.t_encoder_s, raw);
  const DecodedEncoders dec = decodeEncoders(log, p);
  EXPECT_LT((dec.dtheta - raw).norm(), 1e-15);
  const data::Trajectory traj = deadReckon(p, log);
  mrpt::math::TPose2D pose(0, 0, 0);
  for (Eigen::Index k = 1; k < raw.cols(); ++k) pose = composeArc(pose, kin.bodyIncrement(raw.col(k)));
  EXPECT_NEAR(traj.T_world_body.back().x, pose.x, 1e-12);
  EXPECT_NEAR(traj.T_world_body.back().phi, pose.phi, 1e-12);
}

}  // namespace
}  // namespace omniloc::odometry
