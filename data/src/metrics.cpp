#include <omniloc/data/metrics.h>

#include <omniloc/data/error.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <queue>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>
#include <mrpt/math/wrap2pi.h>
#include <mrpt/poses/CPose2D.h>
#include <nlohmann/json.hpp>

namespace omniloc::data {

using mrpt::math::TPose2D;
using mrpt::poses::CPose2D;

Alignment parseAlignment(const std::string& name) {
  if (name == "none") return Alignment::kNone;
  if (name == "first") return Alignment::kFirst;
  if (name == "se2") return Alignment::kSE2;
  throw std::invalid_argument(fmt::format("unknown alignment \"{}\" (none, first, se2)", name));
}

std::string toString(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone: return "none";
    case Alignment::kFirst: return "first";
    case Alignment::kSE2: return "se2";
  }
  return "?";
}

Association parseAssociation(const std::string& name) {
  if (name == "tum") return Association::kTum;
  if (name == "unique") return Association::kUnique;
  if (name == "interpolate") return Association::kInterpolate;
  throw std::invalid_argument(fmt::format("unknown association \"{}\" (tum, unique)", name));
}

std::string toString(Association association) {
  switch (association) {
    case Association::kTum: return "tum";
    case Association::kUnique: return "unique";
    case Association::kInterpolate: return "interpolate";
  }
  return "?";
}

RpeConvention parseRpeConvention(const std::string& name) {
  if (name == "tum") return RpeConvention::kTum;
  if (name == "evo") return RpeConvention::kEvo;
  throw std::invalid_argument(fmt::format("unknown RPE convention \"{}\" (tum, evo)", name));
}

std::string toString(RpeConvention convention) {
  switch (convention) {
    case RpeConvention::kTum: return "tum";
    case RpeConvention::kEvo: return "evo";
  }
  return "?";
}

ErrorStats computeStats(std::vector<double> v) {
  ErrorStats s;
  s.count = v.size();
  if (v.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double x : v) {
    sum += x;
    sum2 += x * x;
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum2 / n);
  s.std = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  const size_t m = v.size() / 2;
  s.median = v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  return s;
}

namespace {

using Pairs = std::vector<std::pair<size_t, size_t>>;

// associate.py's greedy rule without its n * m candidate list. The smallest candidate left
// always joins two untaken stamps that are neighbours in the time order of the untaken stamps
// of both files (a stamp between them would be strictly closer to one end: stamps increase
// strictly within a file), so only neighbours are queued; taking a pair makes its outer
// neighbours adjacent.
Pairs associateTum(const std::vector<double>& tr, const std::vector<double>& te, double max_diff_s) {
  const size_t n = tr.size(), N = tr.size() + te.size(), kNone = N;
  std::vector<size_t> node;  // merged time order: k < n is reference k, else estimate k - n
  node.reserve(N);
  for (size_t r = 0, e = 0; r < n || e < te.size();)
    node.push_back(e == te.size() || (r < n && tr[r] <= te[e]) ? r++ : n + e++);
  std::vector<size_t> prev(N), next(N);
  for (size_t k = 0; k < N; ++k) prev[k] = k == 0 ? kNone : k - 1, next[k] = k + 1 == N ? kNone : k + 1;
  std::vector<char> taken(N, 0);

  struct Candidate {
    double diff;
    size_t ref, est, left, right;  // left, right: positions in `node`
    bool operator>(const Candidate& o) const { return std::tie(diff, ref, est) > std::tie(o.diff, o.ref, o.est); }
  };
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<>> queue;
  auto offer = [&](size_t left, size_t right) {
    if (left == kNone || right == kNone || (node[left] < n) == (node[right] < n)) return;
    const size_t r = std::min(node[left], node[right]), e = std::max(node[left], node[right]) - n;
    const double diff = std::abs(tr[r] - te[e]);
    if (diff < max_diff_s) queue.push({diff, r, e, left, right});
  };
  for (size_t k = 0; k + 1 < N; ++k) offer(k, k + 1);
  Pairs pairs;
  while (!queue.empty()) {
    const Candidate c = queue.top();
    queue.pop();
    if (taken[c.left] || taken[c.right]) continue;
    taken[c.left] = taken[c.right] = 1;
    pairs.emplace_back(c.ref, c.est);
    const size_t before = prev[c.left], after = next[c.right];
    if (before != kNone) next[before] = after;
    if (after != kNone) prev[after] = before;
    offer(before, after);
  }
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  return pairs;
}

Pairs associateUnique(const Trajectory& reference, const Trajectory& estimate, double max_diff_s) {
  const std::vector<double>& tr = reference.t_s;
  std::vector<long> claimed(tr.size(), -1);  // reference index -> estimate index
  std::vector<long> match(estimate.size(), -1);
  for (size_t e = 0; e < estimate.size(); ++e) {
    const double t = estimate.t_s[e];
    auto it = std::lower_bound(tr.begin(), tr.end(), t);
    long best = -1;
    double best_diff = max_diff_s;
    for (auto c : {it - 1, it}) {
      if (c < tr.begin() || c >= tr.end()) continue;
      const double diff = std::abs(*c - t);
      if (diff <= best_diff) {
        best_diff = diff;
        best = c - tr.begin();
      }
    }
    if (best < 0) continue;
    const long prev = claimed[static_cast<size_t>(best)];
    if (prev >= 0) {
      if (std::abs(estimate.t_s[static_cast<size_t>(prev)] - tr[static_cast<size_t>(best)]) <= best_diff) continue;
      match[static_cast<size_t>(prev)] = -1;
    }
    claimed[static_cast<size_t>(best)] = static_cast<long>(e);
    match[e] = best;
  }
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t e = 0; e < match.size(); ++e)
    if (match[e] >= 0) pairs.emplace_back(static_cast<size_t>(match[e]), e);
  return pairs;
}

}  // namespace

std::vector<std::pair<size_t, size_t>> associate(const Trajectory& reference, const Trajectory& estimate,
                                                 double max_diff_s, Association association) {
  if (association == Association::kUnique) return associateUnique(reference, estimate, max_diff_s);
  return associateTum(reference.t_s, estimate.t_s, max_diff_s);
}

TPose2D alignSE2(const Trajectory& reference, const Trajectory& estimate,
                 const std::vector<std::pair<size_t, size_t>>& pairs) {
  double mrx = 0, mry = 0, mex = 0, mey = 0;
  for (auto [r, e] : pairs) {
    mrx += reference.T_world_body[r].x;
    mry += reference.T_world_body[r].y;
    mex += estimate.T_world_body[e].x;
    mey += estimate.T_world_body[e].y;
  }
  const double n = static_cast<double>(pairs.size());
  mrx /= n, mry /= n, mex /= n, mey /= n;
  double dot = 0, cross = 0;
  for (auto [r, e] : pairs) {
    const double ax = estimate.T_world_body[e].x - mex, ay = estimate.T_world_body[e].y - mey;
    const double bx = reference.T_world_body[r].x - mrx, by = reference.T_world_body[r].y - mry;
    dot += ax * bx + ay * by;
    cross += ax * by - ay * bx;
  }
  const double phi = std::atan2(cross, dot);
  const double c = std::cos(phi), s = std::sin(phi);
  return TPose2D(mrx - (c * mex - s * mey), mry - (s * mex + c * mey), phi);
}

EvaluationResult evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluateOptions& options) {
  EvaluationResult res;
  res.options = options;
  res.reference_poses = reference.size();
  res.estimate_poses = estimate.size();
  // kInterpolate: the reference at the estimate times, paired one to one.
  Trajectory interpolated;
  std::vector<std::pair<size_t, size_t>> pairs;
  if (options.association == Association::kInterpolate) {
    for (size_t e = 0; e < estimate.size(); ++e) {
      const double t = estimate.t_s[e];
      const auto hi = std::lower_bound(reference.t_s.begin(), reference.t_s.end(), t);
      if (hi == reference.t_s.end() || (hi == reference.t_s.begin() && *hi != t)) continue;
      const double t_hi = *hi, t_lo = hi == reference.t_s.begin() ? t_hi : *(hi - 1);
      TPose2D p;
      if (t - t_lo > options.max_diff_s || t_hi - t > options.max_diff_s || !interpolate(reference, t, p)) continue;
      pairs.emplace_back(interpolated.size(), e);
      interpolated.push_back(t, p);
    }
  } else {
    pairs = associate(reference, estimate, options.max_diff_s, options.association);
  }
  const Trajectory& ref_poses = options.association == Association::kInterpolate ? interpolated : reference;
  res.matched = pairs.size();
  if (pairs.size() < 2)
    throw std::invalid_argument(fmt::format(
        "only {} pose(s) match within {} s: check that both files use the same clock",
        pairs.size(), options.max_diff_s));

  TPose2D T_ref_est(0, 0, 0);
  if (options.alignment == Alignment::kFirst) {
    const auto [r, e] = pairs.front();
    CPose2D T_est_world(estimate.T_world_body[e]);
    T_est_world.inverse();
    T_ref_est = (CPose2D(ref_poses.T_world_body[r]) + T_est_world).asTPose();
  } else if (options.alignment == Alignment::kSE2) {
    T_ref_est = alignSE2(ref_poses, estimate, pairs);
  }
  res.T_ref_est = T_ref_est;
  const CPose2D align(T_ref_est);

  std::vector<double> pos_err, head_err;
  std::vector<CPose2D> ref, est;
  std::vector<double> t_match;
  for (auto [r, e] : pairs) {
    ref.emplace_back(ref_poses.T_world_body[r]);
    est.push_back(align + CPose2D(estimate.T_world_body[e]));
    t_match.push_back(estimate.t_s[e]);
    pos_err.push_back(std::hypot(est.back().x() - ref.back().x(), est.back().y() - ref.back().y()));
    head_err.push_back(std::abs(mrpt::math::wrapToPi(est.back().phi() - ref.back().phi())) * 180.0 / std::numbers::pi);
  }
  res.ate_m = computeStats(pos_err);
  res.heading_deg = computeStats(head_err);

  std::vector<double> rpe_t, rpe_r;
  for (size_t i = 0; i < t_match.size(); ++i) {
    const double target = t_match[i] + options.delta_s;
    auto it = std::lower_bound(t_match.begin(), t_match.end(), target);
    size_t j = static_cast<size_t>(it - t_match.begin());
    if (j == t_match.size() || (j > 0 && target - t_match[j - 1] < t_match[j] - target)) --j;
    if (std::abs(t_match[j] - target) > options.max_diff_s) continue;
    // MRPT: a - b = b^-1 a.
    const CPose2D A = est[j] - est[i], B = ref[j] - ref[i];
    CPose2D B_inv = B;
    B_inv.inverse();
    const CPose2D E = options.rpe_convention == RpeConvention::kTum ? A + B_inv : B_inv + A;
    rpe_t.push_back(std::hypot(E.x(), E.y()));
    rpe_r.push_back(std::abs(mrpt::math::wrapToPi(E.phi())) * 180.0 / std::numbers::pi);
  }
  res.rpe_translation_m = computeStats(rpe_t);
  res.rpe_rotation_deg = computeStats(rpe_r);
  if (rpe_t.empty())
    res.rpe_empty_reason = fmt::format("no pose pairs {} s apart within max diff {} s (matched poses span {:.3f} s)",
                                       options.delta_s, options.max_diff_s, t_match.back() - t_match.front());
  return res;
}

EvaluationResult evaluateFiles(const std::filesystem::path& reference, const std::filesystem::path& estimate,
                               const EvaluateOptions& options) {
  auto read = [](const std::filesystem::path& path) {
    Trajectory t = readTum(path);
    if (t.empty()) {
      std::error_code ec;
      const bool empty = std::filesystem::file_size(path, ec) == 0 && !ec;
      throw InputError(path.string(), 0, "",
                       empty ? "the file is empty: no poses to evaluate"
                             : "no poses to evaluate (only comments and blank lines)");
    }
    return t;
  };
  const Trajectory ref = read(reference);
  return evaluate(ref, read(estimate), options);
}

std::string formatTable(const EvaluationResult& r) {
  std::string out;
  out += fmt::format(
      "matched {} of {} estimate poses ({} reference), association {}, alignment {}, max diff {} s, RPE "
      "convention {}\n",
      r.matched, r.estimate_poses, r.reference_poses, toString(r.options.association),
      toString(r.options.alignment), r.options.max_diff_s, toString(r.options.rpe_convention));
  if (r.options.alignment != Alignment::kNone)
    out += fmt::format("T_ref_est: x {:.6f} m, y {:.6f} m, phi {:.4f} deg\n", r.T_ref_est.x,
                       r.T_ref_est.y, r.T_ref_est.phi * 180.0 / std::numbers::pi);
  out += fmt::format("{:<26} {:>6} {:>11} {:>11} {:>11} {:>11} {:>11}\n", "metric", "n", "rmse",
                     "mean", "median", "std", "max");
  auto row = [&](const std::string& name, const ErrorStats& s, const std::string& why_empty = "") {
    if (s.empty())
      out += fmt::format("{:<26} {:>6} {:>11}{}\n", name, 0, "n/a", why_empty.empty() ? "" : ": " + why_empty);
    else
      out += fmt::format("{:<26} {:>6} {:>11.6f} {:>11.6f} {:>11.6f} {:>11.6f} {:>11.6f}\n", name, s.count, s.rmse,
                         s.mean, s.median, s.std, s.max);
  };
  row("ATE position [m]", r.ate_m);
  row("heading error [deg]", r.heading_deg);
  row(fmt::format("RPE({} s) trans [m]", r.options.delta_s), r.rpe_translation_m, r.rpe_empty_reason);
  row(fmt::format("RPE({} s) rot [deg]", r.options.delta_s), r.rpe_rotation_deg);
  return out;
}

namespace {
nlohmann::json statsJson(const ErrorStats& s) {
  if (s.empty())
    return {{"count", 0},   {"rmse", nullptr}, {"mean", nullptr}, {"median", nullptr},
            {"std", nullptr}, {"min", nullptr},  {"max", nullptr}};
  return {{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
          {"std", s.std},     {"min", s.min},   {"max", s.max}};
}
}  // namespace

std::string toJsonString(const EvaluationResult& r) {
  nlohmann::json j;
  j["association"] = toString(r.options.association);
  j["alignment"] = toString(r.options.alignment);
  j["max_diff_s"] = r.options.max_diff_s;
  j["delta_s"] = r.options.delta_s;
  j["rpe_convention"] = toString(r.options.rpe_convention);
  j["reference_poses"] = r.reference_poses;
  j["estimate_poses"] = r.estimate_poses;
  j["matched"] = r.matched;
  j["T_ref_est"] = {{"x", r.T_ref_est.x}, {"y", r.T_ref_est.y}, {"phi_rad", r.T_ref_est.phi}};
  j["ate_m"] = statsJson(r.ate_m);
  j["heading_error_deg"] = statsJson(r.heading_deg);
  j["rpe_translation_m"] = statsJson(r.rpe_translation_m);
  j["rpe_rotation_deg"] = statsJson(r.rpe_rotation_deg);
  j["rpe_empty_reason"] = r.rpe_empty_reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.rpe_empty_reason);
  j["max_position_error_m"] = r.ate_m.max;
  j["max_heading_error_deg"] = r.heading_deg.max;
  return j.dump(2);
}

void writeJson(const EvaluationResult& result, const std::filesystem::path& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write file", path.string()));
  out << toJsonString(result) << "\n";
}

}  // namespace omniloc::data
