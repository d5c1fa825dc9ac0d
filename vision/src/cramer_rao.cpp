#include <omniloc/vision/cramer_rao.h>

#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace omniloc::vision {
namespace {

// m(k) of the header for pixels lo..hi, centre mu, sd s.
void masses(int lo, int hi, double mu, double s, double* out) {
  const double k = 1.0 / (std::numbers::sqrt2 * s);
  double e0 = std::erf((lo - 0.5 - mu) * k);
  for (int i = lo; i <= hi; ++i) {
    const double e1 = std::erf((i + 0.5 - mu) * k);
    out[i - lo] = 0.5 * (e1 - e0);
    e0 = e1;
  }
}

// Tobit information of one pixel about its mean, times sigma_n^2.
double censoredInformation(double z) {
  if (z > 8) return 1.0;
  const double phi = std::exp(-0.5 * z * z) / std::sqrt(2 * std::numbers::pi);
  const double Phi = 0.5 * std::erfc(-z / std::numbers::sqrt2), Q = 0.5 * std::erfc(z / std::numbers::sqrt2);
  return Q > 1e-300 ? Phi - z * phi + phi * phi / Q : 1.0;
}

}  // namespace

std::optional<Eigen::Matrix2d> spotCentreBound(const SpotImageModel& m, const Eigen::Vector2d& c) {
  if (!(m.noise_dn > 0) || !(m.sigma_px > 0)) return std::nullopt;
  const int radius = static_cast<int>(std::ceil(5.0 * m.sigma_px));
  const int c0 = static_cast<int>(std::lround(c.x())) - radius, r0 = static_cast<int>(std::lround(c.y())) - radius;
  const int w = 2 * radius + 1;
  const double flux = m.peak_dn * 2 * std::numbers::pi * m.sigma_px * m.sigma_px;
  // theta = (cx, cy, F, s, b); mu at theta and at theta +- h_j e_j.
  const Eigen::Matrix<double, 5, 1> theta(c.x(), c.y(), flux, m.sigma_px, m.background_dn);
  const Eigen::Matrix<double, 5, 1> h(1e-4, 1e-4, 1e-4 * flux, 1e-4 * m.sigma_px, 1e-3);
  std::vector<double> mx(static_cast<size_t>(w)), my(static_cast<size_t>(w));
  auto image = [&](const Eigen::Matrix<double, 5, 1>& t, Eigen::ArrayXXd& mu) {
    masses(c0, c0 + w - 1, t[0], t[3], mx.data());
    masses(r0, r0 + w - 1, t[1], t[3], my.data());
    mu.resize(w, w);
    for (int r = 0; r < w; ++r)
      for (int q = 0; q < w; ++q) mu(r, q) = t[4] + t[2] * mx[static_cast<size_t>(q)] * my[static_cast<size_t>(r)];
  };
  Eigen::ArrayXXd mu0, plus, minus;
  image(theta, mu0);
  std::array<Eigen::ArrayXXd, 5> grad;
  for (int j = 0; j < 5; ++j) {
    Eigen::Matrix<double, 5, 1> tp = theta, tm = theta;
    tp[j] += h[j], tm[j] -= h[j];
    image(tp, plus), image(tm, minus);
    grad[static_cast<size_t>(j)] = (plus - minus) / (2 * h[j]);
  }
  Eigen::Matrix<double, 5, 5> F = Eigen::Matrix<double, 5, 5>::Zero();
  for (int r = 0; r < w; ++r)
    for (int q = 0; q < w; ++q) {
      const double info = censoredInformation((m.full_scale_dn - mu0(r, q)) / m.noise_dn) / (m.noise_dn * m.noise_dn);
      Eigen::Matrix<double, 5, 1> g;
      for (int j = 0; j < 5; ++j) g[j] = grad[static_cast<size_t>(j)](r, q);
      F.noalias() += info * g * g.transpose();
    }
  const Eigen::FullPivLU<Eigen::Matrix<double, 5, 5>> lu(F);
  if (!lu.isInvertible()) return std::nullopt;
  return Eigen::Matrix2d(lu.inverse().topLeftCorner<2, 2>());
}

std::optional<Eigen::Matrix3d> poseBound(const PlaneCamera& camera, const Eigen::Matrix<double, 3, 2>& leds,
                                         const mrpt::math::TPose2D& T, const std::array<Eigen::Matrix2d, 3>& C,
                                         const std::array<bool, 3>& used) {
  const double c = std::cos(T.phi), s = std::sin(T.phi);
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    if (!used[static_cast<size_t>(i)]) continue;
    const Eigen::Vector2d p = leds.row(i).transpose();
    const Eigen::Vector2d q(T.x + c * p.x() - s * p.y(), T.y + s * p.x() + c * p.y());
    const std::optional<Eigen::Vector2d> px = camera.planeToPixel(q);
    if (!px) return std::nullopt;
    Eigen::Matrix2d J_q_px;
    if (!camera.pixelToPlane(*px, &J_q_px)) return std::nullopt;
    const Eigen::Matrix2d cov_q = J_q_px * C[static_cast<size_t>(i)] * J_q_px.transpose();
    Eigen::Matrix<double, 2, 3> J;
    J << 1, 0, -s * p.x() - c * p.y(), 0, 1, c * p.x() - s * p.y();
    info.noalias() += J.transpose() * cov_q.inverse() * J;
    ++n;
  }
  if (n < 2) return std::nullopt;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(info);
  if (!lu.isInvertible()) return std::nullopt;
  return Eigen::Matrix3d(lu.inverse());
}

}  // namespace omniloc::vision
