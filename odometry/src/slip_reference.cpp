#include <omniloc/odometry/slip_reference.h>

#include <omniloc/odometry/integrator.h>

#include "robust_fit.h"
#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <fmt/format.h>

namespace omniloc::odometry {

namespace {

constexpr size_t kMinWindows = 40;

struct Grid {
  std::vector<size_t> k0;  // clean windows [k0, k0 + W] (sample indices)
  Eigen::Index W = 1;
  Eigen::MatrixXd Th;      // 4 x windows: decoded turns
};

Grid windows(const DecodedEncoders& dec, double window_s) {
  Grid g;
  double dt_med = 0;
  g.W = detail::WindowTest::windowSamples(dec, window_s, dt_med);
  const auto K = static_cast<Eigen::Index>(dec.size());
  std::vector<Eigen::Vector4d> th;
  for (Eigen::Index k0 = 0; k0 + g.W < K; k0 += g.W) {
    Eigen::Vector4d t = Eigen::Vector4d::Zero();
    bool clean = true;
    for (Eigen::Index j = k0 + 1; j <= k0 + g.W && clean; ++j) {
      clean = dec.excluded[static_cast<size_t>(j)] == 0;
      t += dec.dtheta.col(j).head<4>();
    }
    if (!clean) continue;
    g.k0.push_back(static_cast<size_t>(k0));
    th.push_back(t);
  }
  g.Th.resize(4, static_cast<Eigen::Index>(th.size()));
  for (size_t w = 0; w < th.size(); ++w) g.Th.col(static_cast<Eigen::Index>(w)) = th[w];
  return g;
}

// Implied turns J log(T_a^-1 T_b) of the windows the reference covers at `offset`; valid[w].
Eigen::MatrixXd impliedTurns(const DecodedEncoders& dec, const Grid& g, const data::Trajectory& ref,
                             const Eigen::MatrixX3d& J, double offset, std::vector<uint8_t>& valid) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(4, static_cast<Eigen::Index>(g.k0.size()));
  valid.assign(g.k0.size(), 0);
  for (size_t w = 0; w < g.k0.size(); ++w) {
    mrpt::math::TPose2D a, b;
    const size_t k0 = g.k0[w];
    if (!data::interpolate(ref, dec.t_s[k0] + offset, a) ||
        !data::interpolate(ref, dec.t_s[k0 + static_cast<size_t>(g.W)] + offset, b))
      continue;
    P.col(static_cast<Eigen::Index>(w)) = J * logRelative(a, b);
    valid[w] = 1;
  }
  return P;
}

// Trimmed mean (lowest 90 %) of the squared differences; infinity with too few windows.
double alignmentCost(const Eigen::MatrixXd& Th, const Eigen::MatrixXd& P, const std::vector<uint8_t>& valid) {
  std::vector<double> d2;
  for (Eigen::Index w = 0; w < Th.cols(); ++w)
    if (valid[static_cast<size_t>(w)])
      for (int i = 0; i < 4; ++i) d2.push_back((Th(i, w) - P(i, w)) * (Th(i, w) - P(i, w)));
  if (d2.size() < 4 * kMinWindows) return std::numeric_limits<double>::infinity();
  const size_t keep = d2.size() * 9 / 10;
  std::nth_element(d2.begin(), d2.begin() + static_cast<long>(keep), d2.end());
  double s = 0;
  for (size_t j = 0; j < keep; ++j) s += d2[j];
  return s / static_cast<double>(keep);
}

}  // namespace

ReferenceSlip referenceSlip(const DecodedEncoders& dec, const data::Trajectory& ref, const data::Platform& platform,
                            const ReferenceSlipOptions& opt) {
  if (dec.dtheta.rows() != 4) throw std::invalid_argument("slip reference: needs a 4-wheel platform");
  if (dec.size() < 3 || ref.size() < 2) throw std::invalid_argument("slip reference: too few samples");
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const Grid g = windows(dec, opt.window_s);
  const double dt = (dec.t_s.back() - dec.t_s.front()) / static_cast<double>(dec.size() - 1);
  const int M = static_cast<int>(std::lround(opt.max_offset_s / dt));
  std::vector<uint8_t> valid;
  std::vector<double> cost(static_cast<size_t>(2 * M + 1));
  int best = 0;
  for (int m = -M; m <= M; ++m) {
    const Eigen::MatrixXd P = impliedTurns(dec, g, ref, J, m * dt, valid);
    cost[static_cast<size_t>(m + M)] = alignmentCost(g.Th, P, valid);
    if (cost[static_cast<size_t>(m + M)] < cost[static_cast<size_t>(best + M)]) best = m;
  }
  if (!std::isfinite(cost[static_cast<size_t>(best + M)]))
    throw std::invalid_argument(
        fmt::format("slip reference: the reference covers fewer than {} windows of {} s", kMinWindows, opt.window_s));
  double offset = best * dt;
  if (best > -M && best < M) {  // parabola through the best shift and its neighbours
    const double c0 = cost[static_cast<size_t>(best + M - 1)], c1 = cost[static_cast<size_t>(best + M)],
                 c2 = cost[static_cast<size_t>(best + M + 1)];
    const double den = c0 - 2 * c1 + c2;
    if (den > 0) offset += 0.5 * dt * (c0 - c2) / den;
  }

  ReferenceSlip out;
  out.clock_offset_s = offset;
  const Eigen::MatrixXd P = impliedTurns(dec, g, ref, J, offset, valid);
  std::vector<Eigen::Index> cols;
  for (size_t w = 0; w < valid.size(); ++w)
    if (valid[w]) cols.push_back(static_cast<Eigen::Index>(w));
  const auto n = static_cast<Eigen::Index>(cols.size());
  const double q = platform.radPerCount(), v0 = q * q / 6.0;
  Eigen::MatrixXd Z(4, n), E(4, n), V(4, n);
  out.floor_rad.resize(4);
  out.top_rad.resize(4);
  out.wheel_models.resize(4);
  out.window_s = static_cast<double>(g.W) * dt;
  for (int i = 0; i < 4; ++i) {
    detail::RowMatrixXd X = detail::RowMatrixXd::Zero(n, 2);
    Eigen::VectorXd d(n), Q(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      const double p = P(i, cols[static_cast<size_t>(j)]);
      X(j, p > 0 ? 0 : 1) = p;
      d(j) = g.Th(i, cols[static_cast<size_t>(j)]) - p;
      Q(j) = p * p;
    }
    const detail::RobustFit f = detail::robustFit(X, d, Q, v0, false, 0.05, 3.5, kMinWindows);
    if (!f.ok) throw std::invalid_argument(fmt::format("slip reference: the fit of wheel {} failed", i + 1));
    out.wheel_models[static_cast<size_t>(i)] = {f.beta(0), f.beta(1), f.knot_q, f.knot_var};
    out.floor_rad[static_cast<size_t>(i)] = std::sqrt(v0 + f.knot_var.front());
    out.top_rad[static_cast<size_t>(i)] = std::sqrt(v0 + f.knot_var.back());
    for (Eigen::Index j = 0; j < n; ++j) {
      E(i, j) = d(j) - X.row(j).dot(f.beta);
      V(i, j) = v0 + detail::excessVariance(f.knot_q, f.knot_var, Q(j), false);
      Z(i, j) = E(i, j) / std::sqrt(V(i, j));
    }
  }
  out.windows = static_cast<size_t>(n);
  const double moving = opt.moving_counts * q;
  ReferenceSlipEvent ev;
  bool open = false;  // an event is being extended
  int quiet = 0;      // compared windows without a visible slip since its last one
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index w = cols[static_cast<size_t>(j)];
    const size_t k0 = g.k0[static_cast<size_t>(w)], k1 = k0 + static_cast<size_t>(g.W);
    if (g.Th.col(w).cwiseAbs().maxCoeff() >= moving) out.driving_s += dec.t_s[k1] - dec.t_s[k0];
    const double zmax = Z.col(j).cwiseAbs().maxCoeff();
    if (!(zmax > opt.threshold_sigma)) {
      ++quiet;
      continue;
    }
    ++out.outlier_windows;
    if (!open || quiet > 1) {  // one quiet window between visible ones does not end an event
      if (open) out.events.push_back(ev);
      ev = ReferenceSlipEvent{};
      ev.t_start_s = dec.t_s[k0];
      open = true;
    }
    ev.t_end_s = dec.t_s[k1];
    quiet = 0;
  }
  if (open) out.events.push_back(ev);
  // Each event's deviation e (summed over its windows, variances summed): one wheel or the body?
  const Eigen::Vector4d nv = nullVector(J);
  for (ReferenceSlipEvent& ev : out.events) {
    Eigen::Vector4d e = Eigen::Vector4d::Zero(), var = Eigen::Vector4d::Zero();
    for (Eigen::Index j = 0; j < n; ++j) {
      const size_t k0 = g.k0[static_cast<size_t>(cols[static_cast<size_t>(j)])];
      if (dec.t_s[k0] < ev.t_start_s || dec.t_s[k0] >= ev.t_end_s) continue;
      e += E.col(j);
      var += V.col(j);
    }
    const Eigen::Vector4d w = var.cwiseInverse();
    // Body: e = J dxi, 1 degree of freedom left (the null direction n).
    const Eigen::Matrix3d A = J.transpose() * w.asDiagonal() * J;
    const Eigen::Vector3d dxi = A.ldlt().solve(J.transpose() * w.asDiagonal() * e);
    const Eigen::Vector4d rb = e - J * dxi;
    ev.chi2_body = rb.dot(w.asDiagonal() * rb);
    // Wheel i alone: e = s u_i, 3 degrees of freedom left.
    ev.chi2_wheel = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 4; ++i) {
      double c = 0;
      for (int k = 0; k < 4; ++k)
        if (k != i) c += w(k) * e(k) * e(k);
      if (c < ev.chi2_wheel) ev.chi2_wheel = c, ev.wheel = i;
    }
    // Chi-square survival with 1 and 3 degrees of freedom.
    const double p_body = std::erfc(std::sqrt(0.5 * ev.chi2_body));
    const double p_wheel = std::erfc(std::sqrt(0.5 * ev.chi2_wheel)) +
                           std::sqrt(2 * ev.chi2_wheel / M_PI) * std::exp(-0.5 * ev.chi2_wheel);
    ev.single_wheel = p_body < 0.01 && p_wheel > p_body;
    ev.slip_rad = e(ev.wheel);
    ev.redundant_rad = nv.dot(e);
    ev.z = e(ev.wheel) / std::sqrt(var(ev.wheel));
  }
  return out;
}

std::vector<double> referenceWheelProbabilities(const ReferenceSlip& rs, const DecodedEncoders& dec,
                                                const data::Trajectory& ref, const data::Platform& platform,
                                                const SlipInterval& iv) {
  if (rs.wheel_models.size() != 4 || iv.first < 1 || iv.last >= dec.size()) return {};
  const size_t a = iv.first - 1, b = iv.last;
  mrpt::math::TPose2D Ta, Tb;
  if (!data::interpolate(ref, dec.t_s[a] + rs.clock_offset_s, Ta) ||
      !data::interpolate(ref, dec.t_s[b] + rs.clock_offset_s, Tb))
    return {};
  for (size_t j = a + 1; j <= b; ++j)
    if (dec.excluded[j]) return {};
  const Eigen::Vector4d P = data::wheelJacobian(platform.layout()) * logRelative(Ta, Tb);
  Eigen::Vector4d e = Eigen::Vector4d::Zero();
  for (size_t j = a + 1; j <= b; ++j) e += dec.dtheta.col(static_cast<Eigen::Index>(j)).head<4>();
  const double q = platform.radPerCount(), v0 = q * q / 6.0;
  // Position-type errors (reference noise, ripple) do not grow with the interval; what grows with
  // speed is taken at the turn per window.
  const double windows = std::max(1.0, (dec.t_s[b] - dec.t_s[a]) / rs.window_s);
  Eigen::Vector4d w;
  for (int i = 0; i < 4; ++i) {
    const ReferenceSlip::WheelModel& m = rs.wheel_models[static_cast<size_t>(i)];
    e(i) -= P(i) + (P(i) > 0 ? m.scale_forward : m.scale_backward) * P(i);
    const double pw = P(i) / windows;
    w(i) = 1.0 / (v0 + detail::excessVariance(m.knot_q, m.knot_var, pw * pw, false));
  }
  // p(wheel i | e) among "wheel i alone slipped", uniform prior, slip amount free (flat).
  std::vector<double> logp(4), p(4);
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    double c = 0;
    for (int k = 0; k < 4; ++k)
      if (k != i) c += w(k) * e(k) * e(k);
    logp[static_cast<size_t>(i)] = -0.5 * c - 0.5 * std::log(w(i));  // flat prior on s: sqrt(2 pi var_i)
    best = std::max(best, logp[static_cast<size_t>(i)]);
  }
  double sum = 0;
  for (int i = 0; i < 4; ++i) sum += p[static_cast<size_t>(i)] = std::exp(logp[static_cast<size_t>(i)] - best);
  for (double& v : p) v /= sum;
  return p;
}

SlipDetectionScore scoreSlipDetection(const ReferenceSlip& ref, const std::vector<SlipInterval>& detected) {
  SlipDetectionScore s;
  s.driving_s = ref.driving_s;
  for (const SlipInterval& iv : detected) s.flagged_s += iv.t_end_s - iv.t_start_s;
  s.events = ref.events.size();
  for (const ReferenceSlipEvent& e : ref.events) {
    const bool hit = std::any_of(detected.begin(), detected.end(), [&](const SlipInterval& iv) {
      return std::min(iv.t_end_s, e.t_end_s) > std::max(iv.t_start_s, e.t_start_s);
    });
    if (!e.single_wheel) {
      ++s.body_events;
      s.body_flagged += hit;
      continue;
    }
    ++s.wheel_events;
    double best = 0;
    const SlipInterval* match = nullptr;
    for (const SlipInterval& iv : detected) {
      const double overlap = std::min(iv.t_end_s, e.t_end_s) - std::max(iv.t_start_s, e.t_start_s);
      if (overlap > best) best = overlap, match = &iv;
    }
    if (!match) continue;
    ++s.detected;
    ++s.named;
    if (match->wheel == e.wheel) ++s.agreed;
  }
  return s;
}

void scoreAttribution(const ReferenceSlip& rs, const DecodedEncoders& dec, const data::Trajectory& ref,
                      const data::Platform& platform, const std::vector<SlipInterval>& detected,
                      SlipDetectionScore& score) {
  for (const SlipInterval& iv : detected) {
    const std::vector<double> p = referenceWheelProbabilities(rs, dec, ref, platform, iv);
    if (p.empty()) continue;
    ++score.intervals_covered;
    score.sum_p_named += p[static_cast<size_t>(iv.wheel)];
    const auto top = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
    if (p[static_cast<size_t>(top)] < 0.9) continue;
    ++score.intervals_attributable;
    score.intervals_agreed += top == iv.wheel;
  }
}

SlipDetectionScore& operator+=(SlipDetectionScore& a, const SlipDetectionScore& b) {
  a.intervals_covered += b.intervals_covered;
  a.intervals_attributable += b.intervals_attributable;
  a.intervals_agreed += b.intervals_agreed;
  a.sum_p_named += b.sum_p_named;
  a.driving_s += b.driving_s;
  a.flagged_s += b.flagged_s;
  a.events += b.events;
  a.wheel_events += b.wheel_events;
  a.body_events += b.body_events;
  a.body_flagged += b.body_flagged;
  a.detected += b.detected;
  a.named += b.named;
  a.agreed += b.agreed;
  return a;
}

}  // namespace omniloc::odometry
