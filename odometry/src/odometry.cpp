#include <omniloc/odometry/odometry.h>

#include <omniloc/odometry/integrator.h>

#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <fmt/os.h>

namespace omniloc::odometry {

namespace {

using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 32>;  // on the stack (N <= 32)

// Least-squares fit J_m^+ (3 x N, zero columns for the excluded wheels) per exclusion mask;
// invalid when the remaining wheels do not see all three body velocities.
class MaskedFits {
 public:
  explicit MaskedFits(const Eigen::MatrixX3d& J) : J_(J), n_(static_cast<int>(J.rows())) {
    if (n_ <= 8) {
      fits_.resize(size_t{1} << n_);
      done_.assign(fits_.size(), 0);
      valid_.assign(fits_.size(), 0);
    }
  }
  // Row-major 3 x N coefficients, or nullptr when the masked wheels cannot determine the motion.
  const double* get(uint32_t mask) {
    if (fits_.empty()) {  // > 8 wheels: no cache
      scratch_ = compute(mask, scratch_valid_);
      return scratch_valid_ ? scratch_.data() : nullptr;
    }
    if (!done_[mask]) {
      bool ok = false;
      fits_[mask] = compute(mask, ok);
      valid_[mask] = ok;
      done_[mask] = 1;
    }
    return valid_[mask] ? fits_[mask].data() : nullptr;
  }

 private:
  std::vector<double> compute(uint32_t mask, bool& ok) const {
    Eigen::MatrixX3d Jm = J_;
    for (int i = 0; i < n_; ++i)
      if (mask & (1u << i)) Jm.row(i).setZero();
    const Eigen::Matrix3d JtJ = Jm.transpose() * Jm;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(JtJ);
    const Eigen::Matrix3d Jfull = J_.transpose() * J_;
    ok = eig.eigenvalues()(0) > 1e-9 * Jfull.trace();
    std::vector<double> out(static_cast<size_t>(3 * n_), 0.0);
    if (!ok) return out;
    const Eigen::Matrix3Xd P = JtJ.ldlt().solve(Jm.transpose());
    for (int r = 0; r < 3; ++r)
      for (int i = 0; i < n_; ++i) out[static_cast<size_t>(r * n_ + i)] = P(r, i);
    return out;
  }

  Eigen::MatrixX3d J_;
  int n_;
  std::vector<std::vector<double>> fits_;
  std::vector<uint8_t> done_, valid_;
  std::vector<double> scratch_;
  bool scratch_valid_ = false;
};

}  // namespace

OdometryResult robustOdometry(const data::Platform& platform, const data::EncoderLog& log,
                              const OdometryOptions& opt) {
  OdometryResult res;
  robustOdometry(platform, log, opt, res);
  return res;
}

void robustOdometry(const data::Platform& platform, const data::EncoderLog& log, const OdometryOptions& opt,
                    OdometryResult& res) {
  decodeEncoders(log, platform, opt.decode, res.decoded);
  const DecodedEncoders& dec = res.decoded;
  const int n = log.wheel_count;
  const size_t K = dec.size();
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  res.slips.clear();
  res.held_samples = 0;
  if (opt.slip.enabled && n == 4) res.slips = detectSlip(dec, platform, opt.slip);
  if (opt.identify_slip_wheels && !res.slips.empty()) opt.identify_slip_wheels(dec, res.slips);

  MaskedFits fits(J);
  res.trajectory.t_s = dec.t_s;
  res.trajectory.T_world_body.resize(K);
  res.covariance.resize(opt.covariance ? K : 0);
  if (K == 0) return;

  const double q = platform.radPerCount();
  const double var_w = q * q / 6.0;
  const double sr2 = opt.slip.radius_tolerance * opt.slip.radius_tolerance;
  ArcIntegrator arc({0, 0, 0});
  res.trajectory.T_world_body[0] = arc.pose();
  if (opt.covariance) res.covariance[0].setZero();
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  Mat3X C = Mat3X::Zero(3, n);
  double xi_last[3] = {0, 0, 0};  // last fitted increment, at sample k_last
  size_t k_last = 0;
  const double* d = dec.dtheta.data();
  const double* F0 = fits.get(0);
  const bool four = n == 4 && F0 != nullptr;
  // Slip intervals are sorted and disjoint: a cursor gives the interval of each sample.
  size_t next_slip = 0;
  const auto nslips = res.slips.size();
  mrpt::math::TPose2D* poses = res.trajectory.T_world_body.data();
  const uint32_t* excluded = dec.excluded.data();
  const bool fast = four && !opt.covariance;
  double F[12] = {};
  if (four) std::copy(F0, F0 + 12, F);
  for (size_t k = 1; k < K; ++k) {
    while (next_slip < nslips && res.slips[next_slip].last < k) ++next_slip;
    if (fast) {  // tight loop over samples outside slip intervals with all wheels valid
      const size_t end = opt.exclude_slipping_wheel && next_slip < nslips ? res.slips[next_slip].first : K;
      size_t j = k;
      for (; j < end && excluded[j] == 0; ++j) {
        const double* dj = d + 4 * j;
        const double x0 = F[0] * dj[0] + F[1] * dj[1] + F[2] * dj[2] + F[3] * dj[3];
        const double x1 = F[4] * dj[0] + F[5] * dj[1] + F[6] * dj[2] + F[7] * dj[3];
        const double x2 = F[8] * dj[0] + F[9] * dj[1] + F[10] * dj[2] + F[11] * dj[3];
        arc.step(x0, x1, x2);
        poses[j] = arc.pose();
      }
      if (j > k) {
        k_last = j - 1;
        const double* dl = d + 4 * k_last;
        for (int r = 0; r < 3; ++r)
          xi_last[r] = F[4 * r] * dl[0] + F[4 * r + 1] * dl[1] + F[4 * r + 2] * dl[2] + F[4 * r + 3] * dl[3];
        k = j - 1;
        continue;
      }
    }
    const double* dk = d + static_cast<size_t>(n) * k;
    const bool in_slip = opt.exclude_slipping_wheel && next_slip < nslips && res.slips[next_slip].first <= k;
    const uint32_t mask = excluded[k] | (in_slip ? 1u << res.slips[next_slip].wheel : 0u);
    double xi[3];
    const double* Fk = fits.get(mask);
    if (Fk) {
      for (int r = 0; r < 3; ++r) {
        double acc = 0;
        for (int i = 0; i < n; ++i) acc += Fk[r * n + i] * dk[i];
        xi_last[r] = xi[r] = acc;
      }
      k_last = k;
    } else {  // hold the last fitted twist (zero before the first fit)
      const double scale = k_last == 0 ? 0.0 : (dec.t_s[k] - dec.t_s[k - 1]) / (dec.t_s[k_last] - dec.t_s[k_last - 1]);
      for (int r = 0; r < 3; ++r) xi[r] = xi_last[r] * scale;
      ++res.held_samples;
    }
    if (opt.covariance) {
      Eigen::Matrix3d A, B;
      composeArcJacobians(arc.pose(), Eigen::Vector3d(xi[0], xi[1], xi[2]), A, B);
      if (Fk) {
        // Column sums instead of dynamic-size products: no heap in the loop.
        Eigen::Matrix3d Qxi = Eigen::Matrix3d::Zero(), AC_BGt = Eigen::Matrix3d::Zero(), BGBGt = Eigen::Matrix3d::Zero();
        Mat3X BG(3, n);
        const Mat3X AC = A * C;
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector3d Fi(Fk[i], Fk[n + i], Fk[2 * n + i]);
          Qxi.noalias() += var_w * Fi * Fi.transpose();
          BG.col(i) = B * Fi * dk[i];
          AC_BGt.noalias() += AC.col(i) * BG.col(i).transpose();
          BGBGt.noalias() += BG.col(i) * BG.col(i).transpose();
        }
        if (in_slip) {
          const SlipInterval& iv = res.slips[next_slip];
          for (int h = 0; h < n; ++h) {
            const double* Fh = fits.get(dec.excluded[k] | (1u << h));
            if (!Fh) continue;
            Eigen::Vector3d diff(-xi[0], -xi[1], -xi[2]);
            for (int i = 0; i < n; ++i) diff += Eigen::Vector3d(Fh[i], Fh[n + i], Fh[2 * n + i]) * dk[i];
            Qxi += iv.wheel_probability[static_cast<size_t>(h)] * diff * diff.transpose();
          }
        }
        P = A * P * A.transpose() + AC_BGt + AC_BGt.transpose() + sr2 * BGBGt + B * Qxi * B.transpose();
        C = AC + sr2 * BG;
      } else {
        P = A * P * A.transpose();  // held twist: no wheel information (uncertainty not modelled)
        C = A * C;
      }
      res.covariance[k] = P;
    }
    arc.step(xi[0], xi[1], xi[2]);
    poses[k] = arc.pose();
  }
}

void writeCovarianceCsv(const data::Trajectory& traj, const std::vector<Eigen::Matrix3d>& cov,
                        const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("t,xx,xy,xphi,yy,yphi,phiphi\n");
  for (size_t k = 0; k < cov.size() && k < traj.size(); ++k) {
    const Eigen::Matrix3d& P = cov[k];
    f.print("{:.6f},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n", traj.t_s[k], P(0, 0), P(0, 1), P(0, 2),
            P(1, 1), P(1, 2), P(2, 2));
  }
}

void rotateCovariance(std::vector<Eigen::Matrix3d>& covariance, double yaw_rad) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 0) = R(1, 1) = std::cos(yaw_rad);
  R(1, 0) = std::sin(yaw_rad);
  R(0, 1) = -R(1, 0);
  for (Eigen::Matrix3d& P : covariance) P = R * P * R.transpose();
}

}  // namespace omniloc::odometry
