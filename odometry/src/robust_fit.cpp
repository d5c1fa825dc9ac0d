#include "robust_fit.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace omniloc::odometry::detail {

namespace {

constexpr int kMaxIterations = 50;

// E[z^2 | |z| < c] for z ~ N(0, 1): the variance a fit on the samples within c sigma sees.
double truncatedVariance(double c) {
  const double phi = std::exp(-0.5 * c * c) / std::sqrt(2 * M_PI);
  return 1.0 - 2.0 * c * phi / std::erf(c / std::sqrt(2.0));
}

constexpr size_t kBinSamples = 100;
constexpr size_t kMaxBins = 8;

// g from the inliers' (Q, r^2): equal-count bins by Q, each its mean r^2 / kappa - v0 at its
// median Q, then non-decreasing by pool adjacent violators (weights: bin counts), >= 0.
void fitExcess(std::vector<std::pair<double, double>>& qr2, double v0, double kappa, std::vector<double>& knot_q,
               std::vector<double>& knot_var) {
  std::sort(qr2.begin(), qr2.end());
  const size_t n = qr2.size();
  const size_t bins = std::clamp<size_t>(n / kBinSamples, 1, kMaxBins);
  std::vector<double> q, v, w;
  for (size_t b = 0; b < bins; ++b) {
    const size_t lo = b * n / bins, hi = (b + 1) * n / bins;
    double s = 0;
    for (size_t j = lo; j < hi; ++j) s += qr2[j].second;
    q.push_back(qr2[(lo + hi) / 2].first);
    v.push_back(s / static_cast<double>(hi - lo) / kappa - v0);
    w.push_back(static_cast<double>(hi - lo));
  }
  // Pool adjacent violators: blocks of equal value, merged while decreasing.
  std::vector<double> bv, bw;
  std::vector<size_t> bn;
  for (size_t j = 0; j < v.size(); ++j) {
    bv.push_back(v[j]), bw.push_back(w[j]), bn.push_back(1);
    while (bv.size() > 1 && bv[bv.size() - 2] > bv.back()) {
      const size_t t = bv.size() - 1;
      bv[t - 1] = (bv[t - 1] * bw[t - 1] + bv[t] * bw[t]) / (bw[t - 1] + bw[t]);
      bw[t - 1] += bw[t];
      bn[t - 1] += bn[t];
      bv.pop_back(), bw.pop_back(), bn.pop_back();
    }
  }
  knot_q = q;
  knot_var.clear();
  for (size_t b = 0; b < bv.size(); ++b)
    for (size_t j = 0; j < bn[b]; ++j) knot_var.push_back(std::max(0.0, bv[b]));
}

}  // namespace

double excessVariance(const std::vector<double>& kq, const std::vector<double>& kv, double Q, bool zero_at_rest) {
  if (kq.empty()) return 0.0;
  if (Q <= kq.front())
    return zero_at_rest && kq.front() > 0 ? kv.front() * std::max(Q, 0.0) / kq.front() : kv.front();
  if (Q >= kq.back()) return kv.back();
  const size_t j = static_cast<size_t>(std::upper_bound(kq.begin(), kq.end(), Q) - kq.begin());  // kq[j-1] < Q < kq[j]
  const double u = (Q - kq[j - 1]) / (kq[j] - kq[j - 1]);
  return kv[j - 1] + u * (kv[j] - kv[j - 1]);
}

RobustFit robustFit(const Eigen::Ref<const RowMatrixXd>& X, const Eigen::Ref<const Eigen::VectorXd>& y,
                    const Eigen::Ref<const Eigen::VectorXd>& Q, double v0,
                    bool zero_at_rest, double beta_sd, double clip, size_t min_inliers) {
  const auto n = y.size();
  const auto p = X.cols();
  RobustFit f;
  f.beta = Eigen::VectorXd::Zero(p);
  f.inlier.assign(static_cast<size_t>(n), 1);
  if (static_cast<size_t>(n) < min_inliers) return f;
  Eigen::VectorXd var = Eigen::VectorXd::Ones(n), r(n);
  // Weighted least squares for beta with the prior beta ~ N(0, beta_sd^2 I).
  auto solveBeta = [&] {
    if (p == 0) return;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(p, p);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(p);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!f.inlier[static_cast<size_t>(j)]) continue;
      A.noalias() += X.row(j).transpose() * X.row(j) / var(j);
      rhs.noalias() += y(j) / var(j) * X.row(j).transpose();
    }
    A.diagonal().array() += 1.0 / (beta_sd * beta_sd);
    f.beta = A.ldlt().solve(rhs);
  };
  auto residuals = [&] {
    r = y;
    if (p) r.noalias() -= X * f.beta;
  };
  // One variance from the median absolute residual.
  auto madVariance = [&] {
    std::vector<double> m(r.data(), r.data() + n);
    for (double& v : m) v = std::abs(v);
    std::nth_element(m.begin(), m.begin() + n / 2, m.end());
    const double mad = 1.4826 * m[static_cast<size_t>(n / 2)];
    f.knot_q = {0.0};
    f.knot_var = {std::max(0.0, mad * mad - v0)};
    var.setConstant(std::max(mad * mad, v0));
  };
  // Start: beta 0, then one weighted solve at the MAD variance.
  r = y;
  madVariance();
  solveBeta();
  residuals();
  madVariance();
  const double kappa = truncatedVariance(clip);
  std::vector<uint8_t> prev;
  std::vector<std::pair<double, double>> qr2;
  for (int it = 0; it < kMaxIterations; ++it) {
    size_t inliers = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      var(j) = v0 + excessVariance(f.knot_q, f.knot_var, Q(j), zero_at_rest);
      f.inlier[static_cast<size_t>(j)] = r(j) * r(j) <= clip * clip * var(j);
      inliers += f.inlier[static_cast<size_t>(j)];
    }
    f.outliers = static_cast<size_t>(n) - inliers;
    if (f.inlier == prev) break;
    if (inliers < min_inliers) return f;
    prev = f.inlier;
    solveBeta();
    residuals();
    qr2.clear();
    for (Eigen::Index j = 0; j < n; ++j)
      if (f.inlier[static_cast<size_t>(j)]) qr2.emplace_back(Q(j), r(j) * r(j));
    fitExcess(qr2, v0, kappa, f.knot_q, f.knot_var);
  }
  f.ok = true;
  return f;
}

}  // namespace omniloc::odometry::detail
