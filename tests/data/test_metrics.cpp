#include <omniloc/data/metrics.h>

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <mrpt/poses/CPose2D.h>

namespace omniloc::data {
namespace {

Trajectory lissajous(double dt, int n) {
  Trajectory t;
  for (int k = 0; k < n; ++k) {
    const double s = k * dt;
    t.push_back(s, {std::sin(0.3 * s), std::sin(0.5 * s) * 0.7, 0.2 * s});
  }
  return t;
}

TEST(Metrics, StatsOfKnownValues) {
  const ErrorStats s = computeStats({3, 1, 2, 4});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
}

TEST(Metrics, AlignmentRecoversRigidTransform) {
  const Trajectory ref = lissajous(0.01, 2000);
  const mrpt::poses::CPose2D T_est_ref(0.3, -1.2, 0.7);
  Trajectory est;
  for (size_t k = 0; k < ref.size(); ++k)
    est.push_back(ref.t_s[k] + 0.004, (T_est_ref + mrpt::poses::CPose2D(ref.T_world_body[k])).asTPose());
  const EvaluationResult r = evaluate(ref, est, {Alignment::kSE2, 0.02, 1.0});
  EXPECT_EQ(r.matched, ref.size());
  EXPECT_LT(r.ate_m.max, 1e-9);
  EXPECT_LT(r.heading_deg.max, 1e-7);
  EXPECT_LT(r.rpe_translation_m.max, 1e-9);
  mrpt::poses::CPose2D inv = T_est_ref;
  inv.inverse();
  EXPECT_NEAR(r.T_ref_est.phi, inv.phi(), 1e-12);
  EXPECT_NEAR(r.T_ref_est.x, inv.x(), 1e-9);

  const EvaluationResult first = evaluate(ref, est, {Alignment::kFirst, 0.02, 1.0});
  EXPECT_LT(first.ate_m.max, 1e-9);
  const EvaluationResult none = evaluate(ref, est, {Alignment::kNone, 0.02, 1.0});
  EXPECT_GT(none.ate_m.min, 0.1);
  // RPE does not depend on a rigid transform of the whole estimate.
  EXPECT_LT(none.rpe_translation_m.max, 1e-9);
}

TEST(Metrics, RpeOfConstantScaleError) {
  // Estimate = reference translation scaled by 1.1 on a straight line at 1 m/s: every 1 s
  // relative motion is 0.1 m too long.
  Trajectory ref, est;
  for (int k = 0; k <= 500; ++k) {
    ref.push_back(k * 0.01, {k * 0.01, 0, 0});
    est.push_back(k * 0.01, {k * 0.011, 0, 0});
  }
  const EvaluationResult r = evaluate(ref, est, {Alignment::kNone, 0.005, 1.0});
  EXPECT_EQ(r.rpe_translation_m.count, 401u);
  EXPECT_NEAR(r.rpe_translation_m.rmse, 0.1, 1e-9);
  EXPECT_NEAR(r.ate_m.max, 0.5, 1e-9);
}

TEST(Metrics, AssociationIsOneToOne) {
  Trajectory ref, est;
  ref.push_back(0.0, {0, 0, 0});
  ref.push_back(1.0, {1, 0, 0});
  est.push_back(0.99, {1, 0, 0});
  est.push_back(1.005, {1, 0, 0});
  est.push_back(5.0, {1, 0, 0});
  const auto pairs = associate(ref, est, 0.02);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].first, 1u);
  EXPECT_EQ(pairs[0].second, 1u);
  EXPECT_THROW(evaluate(ref, est, {}), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::data
