// The learned residual noise model of slip.h: robust fit over disjoint windows.
#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_window.h>

#include "robust_fit.h"
#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::odometry {

namespace {

constexpr double kClip = 3.5;       // windows beyond kClip sigma are left out of the fit
constexpr size_t kMinWindows = 40;  // fewer clean windows: the nominal model
constexpr double kBiasSd = 0.05;    // prior on b: nominal radii off by up to ~10 % (OptiOdom's: 12 %)

}  // namespace

SlipNoiseModel slipNoiseModel(const DecodedEncoders& dec, const data::Platform& platform, const SlipOptions& opt) {
  SlipNoiseModel m = nominalSlipNoise(platform, opt.radius_tolerance);
  if (opt.noise == SlipNoise::nominal) return m;
  if (dec.dtheta.rows() != 4) throw std::invalid_argument("slip noise model: decoded increments are not for 4 wheels");
  const auto K = static_cast<Eigen::Index>(dec.size());
  if (K < 3) {
    m.note = "too short to learn";
    return m;
  }
  const Eigen::VectorXd nv = nullVector(data::wheelJacobian(platform.layout()));
  double dt_med = 0;
  const Eigen::Index W = detail::WindowTest::windowSamples(dec, opt.window_s, dt_med);

  std::vector<double> S, Q;
  std::vector<Eigen::Matrix<double, 1, 8>> X;  // Theta+_i, Theta-_i
  for (Eigen::Index k0 = 1; k0 + W - 1 < K; k0 += W) {
    double Th[4] = {0, 0, 0, 0};
    Eigen::Matrix<double, 1, 8> x = Eigen::Matrix<double, 1, 8>::Zero();
    bool clean = true;
    for (Eigen::Index j = k0; j < k0 + W && clean; ++j) {
      clean = dec.excluded[static_cast<size_t>(j)] == 0;
      double sj = 0;
      for (int i = 0; i < 4; ++i) sj += nv(i) * dec.dtheta(i, j);
      for (int i = 0; i < 4; ++i) {
        Th[i] += dec.dtheta(i, j);
        const double r = dec.dtheta(i, j) - nv(i) * sj;  // rigid part (I - n n^T) dtheta
        x(r > 0 ? i : 4 + i) += r;
      }
    }
    if (!clean) continue;
    double s = 0, qq = 0;
    for (int i = 0; i < 4; ++i) {
      s += nv(i) * Th[i];
      qq += nv(i) * nv(i) * Th[i] * Th[i];
    }
    S.push_back(s);
    Q.push_back(qq);
    X.push_back(x);
  }
  const auto nw = static_cast<Eigen::Index>(S.size());
  Eigen::MatrixXd Xm(nw, 8);
  for (Eigen::Index j = 0; j < nw; ++j) Xm.row(j) = X[static_cast<size_t>(j)];
  const detail::RobustFit f = detail::robustFit(Xm, Eigen::Map<const Eigen::VectorXd>(S.data(), nw),
                                                Eigen::Map<const Eigen::VectorXd>(Q.data(), nw), m.quantisation_var,
                                                true, kBiasSd, kClip, kMinWindows);
  if (!f.ok) {
    m.note = fmt::format("{} clean windows ({} within {} sigma), fewer than {}: nominal model", nw,
                         nw - static_cast<Eigen::Index>(f.outliers), kClip, kMinWindows);
    return m;
  }
  m.kind = SlipNoise::learned;
  m.speed_var = 0;
  m.knot_q = f.knot_q;
  m.knot_var = f.knot_var;
  m.windows = static_cast<size_t>(nw);
  m.outliers = f.outliers;
  for (int i = 0; i < 4; ++i) {
    m.bias_forward[i] = f.beta(i);
    m.bias_backward[i] = f.beta(4 + i);
  }
  return m;
}

std::string describe(const SlipNoiseModel& m) {
  if (m.kind == SlipNoise::nominal)
    return fmt::format("nominal (quantisation {:.2g} rad + radius tolerance {:.3g}){}", std::sqrt(m.quantisation_var),
                       std::sqrt(m.speed_var), m.note.empty() ? "" : "; " + m.note);
  std::string sd;
  for (size_t j = 0; j < m.knot_q.size(); ++j)
    sd += fmt::format("{}{:.3g} at {:.3g}", j ? ", " : "", std::sqrt(m.quantisation_var + m.knot_var[j]),
                      std::sqrt(m.knot_q[j]));
  return fmt::format(
      "learned on {} windows ({} beyond {} sigma): sd [rad] {} (rad of turn, sqrt sum n_i^2 Theta_i^2); "
      "bias forward [{:.2g} {:.2g} {:.2g} {:.2g}] backward [{:.2g} {:.2g} {:.2g} {:.2g}] rad/rad; quantisation {:.2g} rad",
      m.windows, m.outliers, kClip, sd, m.bias_forward[0], m.bias_forward[1], m.bias_forward[2], m.bias_forward[3],
      m.bias_backward[0], m.bias_backward[1], m.bias_backward[2], m.bias_backward[3], std::sqrt(m.quantisation_var));
}

}  // namespace omniloc::odometry
