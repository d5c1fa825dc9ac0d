#pragma once
// Trajectory accuracy against a reference, with the conventions of the TUM RGB-D benchmark
// scripts (so figures compare with published ones):
// - association (Association): kTum, as associate.py: every pair (reference, estimate) with
//   |t_ref - t_est| < max_diff_s is a candidate; candidates are taken in increasing order of
//   (difference, reference index, estimate index) when neither end is taken yet, so an
//   estimate that loses its nearest reference takes the next one, and on equal difference the
//   earlier reference (then the earlier estimate) wins. kUnique (omniloc's earlier rule): each
//   estimate to its nearest reference within max_diff_s (inclusive; on a tie the later one),
//   one-to-one, a reference claimed twice keeps the closer (on a tie the earlier) estimate and
//   the other estimate stays unmatched; kInterpolate: each estimate against the reference
//   interpolated at its time (interpolate(), trajectory.h) when both bracketing reference poses
//   lie within max_diff_s of it: what a per-frame accuracy needs when the reference is sampled
//   at a few hundred hertz (the nearest pose is up to half a period off in time);
// - ATE: position error after alignment (none, first pose, or least-squares SE(2) = Horn's
//   method restricted to the plane);
// - RPE over delta_s: for each matched i, j is the match closest to t_i + delta_s (skipped if
//   farther than max_diff_s); with the relative motions A = est_i^-1 est_j, B = ref_i^-1 ref_j
//   the error E is (RpeConvention)
//     kTum: E = A B^-1 = (est_j^-1 est_i)^-1 (ref_j^-1 ref_i), as evaluate_rpe.py
//           (ominus(ominus(est_j, est_i), ominus(ref_j, ref_i))): |E.t| = |t_A - R(phi_A - phi_B) t_B|;
//     kEvo: E = B^-1 A = (ref_i^-1 ref_j)^-1 (est_i^-1 est_j), as evo and the TUM RGB-D paper
//           write it: |E.t| = |t_A - t_B|;
//   translation |E.t|, rotation |E.phi| = |phi_A - phi_B| (the same in both). No such pair
//   (delta_s longer than the run, gaps): empty stats and rpe_empty_reason.

#include <omniloc/data/trajectory.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace omniloc::data {

enum class Alignment { kNone, kFirst, kSE2 };
Alignment parseAlignment(const std::string& name);  // "none" | "first" | "se2"
std::string toString(Alignment alignment);

enum class Association { kTum, kUnique, kInterpolate };
Association parseAssociation(const std::string& name);  // "tum" | "unique" | "interpolate"
std::string toString(Association association);

enum class RpeConvention { kTum, kEvo };
RpeConvention parseRpeConvention(const std::string& name);  // "tum" | "evo"
std::string toString(RpeConvention convention);

// count 0 = no values (the others are then meaningless: null in JSON, n/a in the table).
struct ErrorStats {
  size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
  bool empty() const { return count == 0; }
};
ErrorStats computeStats(std::vector<double> values);

// Index pairs (reference, estimate), in estimate-time order. O((n + m) log(n + m)).
std::vector<std::pair<size_t, size_t>> associate(const Trajectory& reference,
                                                 const Trajectory& estimate, double max_diff_s,
                                                 Association association = Association::kTum);

// T_ref_est minimising sum |p_ref - T_ref_est * p_est|^2 over the pairs (planar Horn/Kabsch).
mrpt::math::TPose2D alignSE2(const Trajectory& reference, const Trajectory& estimate,
                             const std::vector<std::pair<size_t, size_t>>& pairs);

struct EvaluateOptions {
  Alignment alignment = Alignment::kSE2;
  double max_diff_s = 0.02;
  double delta_s = 1.0;
  Association association = Association::kTum;
  RpeConvention rpe_convention = RpeConvention::kTum;
};

struct EvaluationResult {
  EvaluateOptions options;
  size_t reference_poses = 0, estimate_poses = 0, matched = 0;
  mrpt::math::TPose2D T_ref_est;     // alignment applied to the estimate
  ErrorStats ate_m;                  // position error after alignment
  ErrorStats heading_deg;            // |heading error| after alignment
  ErrorStats rpe_translation_m;
  ErrorStats rpe_rotation_deg;
  std::string rpe_empty_reason;      // why the RPE stats are empty; "" when they are not
};

// Throws std::invalid_argument when fewer than two poses match.
EvaluationResult evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluateOptions& options);
// readTum of both files, then evaluate; throws InputError naming a file without poses.
EvaluationResult evaluateFiles(const std::filesystem::path& reference, const std::filesystem::path& estimate,
                               const EvaluateOptions& options);

std::string formatTable(const EvaluationResult& result);
void writeJson(const EvaluationResult& result, const std::filesystem::path& path);
std::string toJsonString(const EvaluationResult& result);

}  // namespace omniloc::data
