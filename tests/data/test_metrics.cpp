#include <omniloc/data/metrics.h>

#include <omniloc/data/error.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <tuple>

#include <Eigen/Core>
#include <Eigen/LU>
#include <gtest/gtest.h>
#include <mrpt/poses/CPose2D.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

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

// One relative motion: the reference goes 1 m along x, the estimate too but turns 0.1 rad.
// A = (1, 0, 0.1), B = (1, 0, 0): tum E = A B^-1 has t = (1, 0) - R(0.1) (1, 0), length
// 2 sin(0.05); evo E = B^-1 A has t = (1, 0) - (1, 0) = 0. Rotation 0.1 rad in both.
TEST(Metrics, RpeConventionsOnOneMotion) {
  Trajectory ref, est;
  ref.push_back(0, {0, 0, 0});
  ref.push_back(1, {1, 0, 0});
  est.push_back(0, {0, 0, 0});
  est.push_back(1, {1, 0, 0.1});
  EvaluateOptions o;
  o.alignment = Alignment::kNone;
  const EvaluationResult tum = evaluate(ref, est, o);
  o.rpe_convention = RpeConvention::kEvo;
  const EvaluationResult evo = evaluate(ref, est, o);
  ASSERT_EQ(tum.rpe_translation_m.count, 1u);
  ASSERT_EQ(evo.rpe_translation_m.count, 1u);
  EXPECT_NEAR(tum.rpe_translation_m.rmse, 2 * std::sin(0.05), 1e-12);
  EXPECT_NEAR(evo.rpe_translation_m.rmse, 0, 1e-12);
  EXPECT_NEAR(tum.rpe_rotation_deg.rmse, 0.1 * 180 / std::numbers::pi, 1e-9);
  EXPECT_NEAR(evo.rpe_rotation_deg.rmse, 0.1 * 180 / std::numbers::pi, 1e-9);
}

Eigen::Matrix3d homogeneous(const mrpt::math::TPose2D& p) {
  Eigen::Matrix3d H;
  H << std::cos(p.phi), -std::sin(p.phi), p.x, std::sin(p.phi), std::cos(p.phi), p.y, 0, 0, 1;
  return H;
}

// A curving reference and an estimate with seeded jitter: 2 mm in position, and in heading
// growing along the run (sigma 0.005 rad per second). With exact positions the tum error of a
// pair turns with the heading error at its later pose, the evo error with that at its earlier
// one, so tum comes out larger here. RPE rmse of each convention against the definitions
// written with 3x3 matrices.
TEST(Metrics, RpeConventionsOnJitteryData) {
  const Trajectory ref = lissajous(0.01, 1001);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1);
  Trajectory est;
  for (size_t k = 0; k < ref.size(); ++k) {
    const mrpt::math::TPose2D& p = ref.T_world_body[k];
    const double dx = 0.002 * noise(rng), dy = 0.002 * noise(rng), dphi = 0.005 * ref.t_s[k] * noise(rng);
    est.push_back(ref.t_s[k], {p.x + dx, p.y + dy, p.phi + dphi});
  }
  const size_t step = 100;  // delta 1 s at 100 Hz
  double sum_tum = 0, sum_evo = 0, sum_rot = 0;
  size_t n = 0;
  for (size_t i = 0; i + step < ref.size(); ++i, ++n) {
    const size_t j = i + step;
    const Eigen::Matrix3d A = homogeneous(est.T_world_body[i]).inverse() * homogeneous(est.T_world_body[j]);
    const Eigen::Matrix3d B = homogeneous(ref.T_world_body[i]).inverse() * homogeneous(ref.T_world_body[j]);
    const Eigen::Matrix3d E_tum = A * B.inverse(), E_evo = B.inverse() * A;
    sum_tum += E_tum.block<2, 1>(0, 2).squaredNorm();
    sum_evo += E_evo.block<2, 1>(0, 2).squaredNorm();
    sum_rot += std::pow(std::atan2(E_tum(1, 0), E_tum(0, 0)) * 180 / std::numbers::pi, 2);
  }
  const double tum_rmse = std::sqrt(sum_tum / n), evo_rmse = std::sqrt(sum_evo / n), rot_rmse = std::sqrt(sum_rot / n);
  ASSERT_GT(tum_rmse, 1.1 * evo_rmse);  // the data tells the two apart

  EvaluateOptions o{Alignment::kNone, 0.005, 1.0};
  const EvaluationResult tum = evaluate(ref, est, o);
  o.rpe_convention = RpeConvention::kEvo;
  const EvaluationResult evo = evaluate(ref, est, o);
  ASSERT_EQ(tum.rpe_translation_m.count, n);
  ASSERT_EQ(evo.rpe_translation_m.count, n);
  EXPECT_NEAR(tum.rpe_translation_m.rmse, tum_rmse, 1e-12);
  EXPECT_NEAR(evo.rpe_translation_m.rmse, evo_rmse, 1e-12);
  EXPECT_NEAR(tum.rpe_rotation_deg.rmse, rot_rmse, 1e-9);
  EXPECT_NEAR(evo.rpe_rotation_deg.rmse, rot_rmse, 1e-9);
  std::printf("RPE(1 s) trans rmse on jittery data: tum %.6f m, evo %.6f m; rot %.4f deg\n", tum_rmse, evo_rmse,
              rot_rmse);
}

// RPE over a delta longer than the trajectory has no pairs: count 0, null in JSON, n/a with the
// reason in the table (not rmse 0).
TEST(Metrics, RpeWithoutPairsIsEmptyNotZero) {
  Trajectory ref, est;
  for (int k = 0; k <= 50; ++k) {
    ref.push_back(k * 0.01, {k * 0.01, 0, 0});
    est.push_back(k * 0.01, {k * 0.011, 0, 0});
  }
  EvaluateOptions o;
  o.alignment = Alignment::kNone;
  o.max_diff_s = 0.005;
  o.delta_s = 1.0;
  const EvaluationResult r = evaluate(ref, est, o);
  EXPECT_EQ(r.matched, 51u);
  EXPECT_TRUE(r.rpe_translation_m.empty());
  EXPECT_TRUE(r.rpe_rotation_deg.empty());
  EXPECT_FALSE(r.ate_m.empty());
  const std::string reason = "no pose pairs 1 s apart within max diff 0.005 s (matched poses span 0.500 s)";
  EXPECT_EQ(r.rpe_empty_reason, reason);

  const nlohmann::json j = nlohmann::json::parse(toJsonString(r));
  for (const char* stat : {"rpe_translation_m", "rpe_rotation_deg"}) {
    EXPECT_EQ(j[stat]["count"], 0) << stat;
    for (const char* f : {"rmse", "mean", "median", "std", "min", "max"})
      EXPECT_TRUE(j[stat][f].is_null()) << stat << f;
  }
  EXPECT_EQ(j["rpe_empty_reason"], reason);
  EXPECT_DOUBLE_EQ(j["ate_m"]["max"].get<double>(), r.ate_m.max);

  const std::string table = formatTable(r);
  EXPECT_NE(table.find("RPE(1 s) trans [m]              0         n/a: " + reason + "\n"), std::string::npos) << table;
  EXPECT_NE(table.find("RPE(1 s) rot [deg]              0         n/a\n"), std::string::npos) << table;

  // With pairs: numbers, and no reason.
  o.delta_s = 0.2;
  const EvaluationResult full = evaluate(ref, est, o);
  EXPECT_EQ(full.rpe_translation_m.count, 31u);
  EXPECT_TRUE(full.rpe_empty_reason.empty());
  const nlohmann::json jf = nlohmann::json::parse(toJsonString(full));
  EXPECT_NEAR(jf["rpe_translation_m"]["rmse"].get<double>(), 0.02, 1e-9);
  EXPECT_TRUE(jf["rpe_empty_reason"].is_null());
  EXPECT_EQ(formatTable(full).find("n/a"), std::string::npos);
}

TEST(Metrics, AssociationIsOneToOne) {
  Trajectory ref, est;
  ref.push_back(0.0, {0, 0, 0});
  ref.push_back(1.0, {1, 0, 0});
  est.push_back(0.99, {1, 0, 0});
  est.push_back(1.005, {1, 0, 0});
  est.push_back(5.0, {1, 0, 0});
  for (Association a : {Association::kTum, Association::kUnique}) {
    const auto pairs = associate(ref, est, 0.02, a);
    ASSERT_EQ(pairs.size(), 1u);
    EXPECT_EQ(pairs[0].first, 1u);
    EXPECT_EQ(pairs[0].second, 1u);
  }
  EXPECT_THROW(evaluate(ref, est, {}), std::invalid_argument);
}

// An empty file is named as such, not reported as a clock mismatch.
TEST(Metrics, EmptyFileIsNamed) {
  test::TempDir dir;
  const auto ref = dir.write("groundtruth.tum", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n");
  const auto empty = dir.write("odometry.tum", "");
  const auto comments = dir.write("comments.tum", "# t x y z qx qy qz qw\n\n");
  test::expectError<InputError>([&] { evaluateFiles(ref, empty, {}); },
                                empty.string() + ": the file is empty: no poses to evaluate");
  test::expectError<InputError>([&] { evaluateFiles(empty, ref, {}); },
                                empty.string() + ": the file is empty: no poses to evaluate");
  test::expectError<InputError>([&] { evaluateFiles(ref, comments, {}); },
                                comments.string() + ": no poses to evaluate (only comments and blank lines)");
  EXPECT_EQ(evaluateFiles(ref, ref, {}).matched, 2u);
  // Poses on another clock still get the clock hint.
  const auto later = dir.write("later.tum", "100 0 0 0 0 0 0 1\n101 1 0 0 0 0 0 1\n");
  EXPECT_THROW(
      {
        try {
          evaluateFiles(ref, later, {});
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("same clock"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
}

Trajectory stamps(const std::vector<double>& t) {
  Trajectory traj;
  for (double s : t) traj.push_back(s, {s, 0, 0});
  return traj;
}

using Pairs = std::vector<std::pair<size_t, size_t>>;

// associate.py written out: every candidate, sorted by (difference, t_ref, t_est), taken
// greedily; returned in estimate order.
Pairs associatePy(const Trajectory& ref, const Trajectory& est, double max_diff_s) {
  std::vector<std::tuple<double, double, double, size_t, size_t>> candidates;
  for (size_t r = 0; r < ref.size(); ++r)
    for (size_t e = 0; e < est.size(); ++e) {
      const double diff = std::abs(ref.t_s[r] - est.t_s[e]);
      if (diff < max_diff_s) candidates.emplace_back(diff, ref.t_s[r], est.t_s[e], r, e);
    }
  std::sort(candidates.begin(), candidates.end());
  std::set<size_t> used_ref, used_est;
  Pairs pairs;
  for (const auto& [diff, tr, te, r, e] : candidates)
    if (!used_ref.count(r) && !used_est.count(e)) {
      used_ref.insert(r), used_est.insert(e);
      pairs.emplace_back(r, e);
    }
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  return pairs;
}

// Reference every 30 ms, estimates in pairs at +0 and +12 ms of every 60 ms: the +12 ms one is
// nearest to the reference its +0 neighbour holds, and 18 ms from the next reference.
TEST(Metrics, TumAssociationTakesTheNextReference) {
  Trajectory ref, est;
  for (int k = 0; k < 1000; ++k) ref.push_back(0.030 * k, {0.030 * k, 0, 0});
  for (int k = 0; k < 500; ++k) {
    est.push_back(0.060 * k, {0.060 * k, 0, 0});
    est.push_back(0.060 * k + 0.012, {0.060 * k + 0.012, 0, 0});
  }
  const Pairs tum = associate(ref, est, 0.02, Association::kTum);
  ASSERT_EQ(tum.size(), 1000u);
  for (size_t k = 0; k < tum.size(); ++k) EXPECT_EQ(tum[k], std::make_pair(k, k));
  EXPECT_EQ(tum, associatePy(ref, est, 0.02));
  const Pairs unique = associate(ref, est, 0.02, Association::kUnique);
  ASSERT_EQ(unique.size(), 500u);
  for (size_t k = 0; k < unique.size(); ++k) EXPECT_EQ(unique[k], std::make_pair(2 * k, 2 * k));
  EvaluateOptions o;
  EXPECT_EQ(evaluate(ref, est, o).matched, 1000u);  // tum is the default
  o.association = Association::kUnique;
  EXPECT_EQ(evaluate(ref, est, o).matched, 500u);
}

// Differences exact in binary (multiples of 1/4): the ties are real ties.
TEST(Metrics, TumAssociationTieGoesToTheEarlierReference) {
  EXPECT_EQ(associate(stamps({0, 0.5}), stamps({0.25}), 0.3, Association::kTum), (Pairs{{0, 0}}));
  EXPECT_EQ(associate(stamps({0.25}), stamps({0, 0.5}), 0.3, Association::kTum), (Pairs{{0, 0}}));
  // (0.25, r0, e0) before (0.25, r1, e0): r1 is left for e1. Taking r1 for e0 would leave
  // both r0 and e1 unmatched.
  EXPECT_EQ(associate(stamps({0, 0.5}), stamps({0.25, 0.75}), 0.3, Association::kTum), (Pairs{{0, 0}, {1, 1}}));
  // The earlier rule takes the later reference on a tie, and a claimed reference stays with
  // the earlier estimate on a tie: e1 is left unmatched.
  EXPECT_EQ(associate(stamps({0, 0.5}), stamps({0.25}), 0.3, Association::kUnique), (Pairs{{1, 0}}));
  EXPECT_EQ(associate(stamps({0, 0.5}), stamps({0.25, 0.75}), 0.3, Association::kUnique), (Pairs{{1, 0}}));
  // max_diff is exclusive for tum (as associate.py), inclusive for unique.
  EXPECT_TRUE(associate(stamps({0}), stamps({0.25}), 0.25, Association::kTum).empty());
  EXPECT_EQ(associate(stamps({0}), stamps({0.25}), 0.25, Association::kUnique), (Pairs{{0, 0}}));
}

TEST(Metrics, TumAssociationDiffersFromNearest) {
  // e1 (0.04) is nearest to r0, which e0 holds at difference 0; greedy gives it r1 (0.06).
  const Trajectory ref = stamps({0, 0.1}), est = stamps({0, 0.04});
  EXPECT_EQ(associate(ref, est, 0.1, Association::kTum), (Pairs{{0, 0}, {1, 1}}));
  EXPECT_EQ(associate(ref, est, 0.1, Association::kUnique), (Pairs{{0, 0}}));
  // e1 (0.55) holds r1 (0.6); e0 (0.35) and e2 (0.85), both nearest to r1, fall back to r0 and
  // r2 (0.35 away). The earlier rule matches e1 only.
  const Trajectory ref3 = stamps({0, 0.6, 1.2}), est3 = stamps({0.35, 0.55, 0.85});
  EXPECT_EQ(associate(ref3, est3, 0.4, Association::kTum), (Pairs{{0, 0}, {1, 1}, {2, 2}}));
  EXPECT_EQ(associate(ref3, est3, 0.4, Association::kUnique), (Pairs{{1, 1}}));
}

// The neighbour-queue implementation against associate.py's n * m candidate list, on stamps on
// a 1/1024 s grid (many exact ties), several rates and windows.
TEST(Metrics, TumAssociationEqualsTheScriptOnRandomStamps) {
  std::mt19937 rng(19);
  for (int trial = 0; trial < 200; ++trial) {
    std::uniform_int_distribution<int> count(0, 60), grid(0, 400);
    auto draw = [&] {
      std::set<int> k;
      const int n = count(rng);
      while (static_cast<int>(k.size()) < n) k.insert(grid(rng));
      std::vector<double> t;
      for (int v : k) t.push_back(v / 1024.0);
      return stamps(t);
    };
    const Trajectory ref = draw(), est = draw();
    const double max_diff_s = std::uniform_int_distribution<int>(1, 40)(rng) / 1024.0;
    SCOPED_TRACE("trial " + std::to_string(trial));
    EXPECT_EQ(associate(ref, est, max_diff_s, Association::kTum), associatePy(ref, est, max_diff_s));
  }
}

// kInterpolate: an exact estimate sampled between the reference's 200 Hz poses scores ~0 (the
// interpolation error of a smooth path), where nearest-pose association scores its motion over
// the time difference; estimates beyond the reference or in a gap wider than max_diff are left out.
TEST(Metrics, InterpolatedAssociationScoresBetweenReferenceSamples) {
  Trajectory reference;
  for (int k = 0; k <= 2000; ++k) {
    const double t = 0.005 * k;
    if (t > 4.0 && t < 4.1) continue;  // a 0.1 s gap
    reference.push_back(t, {0.3 * t, 0.1 * std::sin(t), 0.05 * t});
  }
  Trajectory estimate;
  for (int k = 0; k < 400; ++k) {
    const double t = 0.0021 + 0.0333 * k;  // 30 Hz, off the reference's grid, past its end at the last
    estimate.push_back(t, {0.3 * t, 0.1 * std::sin(t), 0.05 * t});
  }
  EvaluateOptions o;
  o.alignment = Alignment::kNone;
  const EvaluationResult nearest = evaluate(reference, estimate, o);
  o.association = Association::kInterpolate;
  const EvaluationResult interp = evaluate(reference, estimate, o);
  EXPECT_EQ(toString(parseAssociation("interpolate")), "interpolate");
  // Matched: every estimate inside [0, 10] s but the three in the gap (4.0, 4.1) s.
  size_t in_gap = 0, past = 0;
  for (double t : estimate.t_s) in_gap += t > 4.0 && t < 4.1, past += t > 10.0;
  EXPECT_EQ(in_gap, 3u);
  EXPECT_EQ(interp.matched, estimate.size() - in_gap - past);
  EXPECT_LT(interp.ate_m.max, 1e-6);     // linear interpolation of a smooth path, 5 ms apart
  EXPECT_GT(nearest.ate_m.max, 0.3e-3);  // up to 2.5 ms at 0.3 m/s
  EXPECT_LT(interp.heading_deg.max, 1e-9);
}

}  // namespace
}  // namespace omniloc::data
