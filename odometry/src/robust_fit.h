// Private to odometry/: the robust linear model with a speed-dependent variance that the
// learned slip noise (slip.h) and the motion-capture slip reference (slip_reference.h) fit:
//   y_j = X_j beta + e_j,  var(e_j) = v0 + g(Q_j),
// g non-negative, non-decreasing and piecewise linear in Q through one knot per bin of at least
// 100 samples sorted by Q (at most 8), flat beyond the last and, below the first, flat or (with
// zero_at_rest: wheels at rest add no noise above quantisation) linear to g(0) = 0; by iterated
// weighted least
// squares on the samples within `clip` sigma (the slips they hold are left out), each bin's
// variance corrected for that truncation, then made monotone (pool adjacent violators).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace omniloc::odometry::detail {

// g above: knots Q and values; empty: 0.
double excessVariance(const std::vector<double>& knot_q, const std::vector<double>& knot_var, double Q,
                      bool zero_at_rest);

// Row-major: one row per sample, appended as they come (SlipNoiseLearner).
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct RobustFit {
  Eigen::VectorXd beta;
  std::vector<double> knot_q, knot_var;  // g
  std::vector<uint8_t> inlier;           // per sample, within clip sigma at the end
  size_t outliers = 0;
  bool ok = false;                       // false: fewer than min_inliers samples within clip sigma
};

// X: n x p (p may be 0), y, Q: n; prior beta ~ N(0, beta_sd^2 I) (directions of X that the
// data do not determine stay near 0).
RobustFit robustFit(const Eigen::Ref<const RowMatrixXd>& X, const Eigen::Ref<const Eigen::VectorXd>& y,
                    const Eigen::Ref<const Eigen::VectorXd>& Q, double v0,
                    bool zero_at_rest, double beta_sd, double clip = 3.5, size_t min_inliers = 40);

}  // namespace omniloc::odometry::detail
