#include <omniloc/odometry/odometry.h>

#include <omniloc/odometry/integrator.h>

#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

void fusedOdometry(const data::Platform& platform, const data::EncoderLog& log, const OdometryOptions& opt,
                   OdometryResult& res) {
  // A whole-recording wheel identification hook (camera twist) needs every interval before integrating.
  if (log.wheel_count != 4 || !opt.slip.enabled || opt.identify_slip_wheels) {
    robustOdometry(platform, log, opt, res);
    return;
  }
  decodeEncoders(log, platform, opt.decode, res.decoded);
  const DecodedEncoders& dec = res.decoded;
  constexpr int n = 4;
  const size_t K = dec.size();
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const Eigen::VectorXd nv = nullVector(J);  // throws like detectSlip for a bad layout
  res.slips.clear();
  res.held_samples = 0;
  MaskedFits fits(J);
  res.trajectory.t_s = dec.t_s;
  res.trajectory.T_world_body.resize(K);
  res.covariance.resize(opt.covariance ? K : 0);
  if (K == 0) return;

  // Integration state and per-sample step: the body of robustOdometry's loop.
  const double q = platform.radPerCount();
  const double var_w = q * q / 6.0;
  const double sr2 = opt.slip.radius_tolerance * opt.slip.radius_tolerance;
  ArcIntegrator arc({0, 0, 0});
  res.trajectory.T_world_body[0] = arc.pose();
  if (opt.covariance) res.covariance[0].setZero();
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  Mat3X C = Mat3X::Zero(3, n);
  double xi_last[3] = {0, 0, 0};
  size_t k_last = 0;
  const double* d = dec.dtheta.data();
  const double* F0 = fits.get(0);
  const bool fast = F0 != nullptr && !opt.covariance;
  double F[12] = {};
  if (F0) std::copy(F0, F0 + 12, F);
  mrpt::math::TPose2D* poses = res.trajectory.T_world_body.data();
  const uint32_t* excluded = dec.excluded.data();
  // Samples [j0, j1), all inside `iv` (the interval whose wheel is excluded) or outside any (nullptr).
  auto integrate = [&](size_t j0, size_t j1, const SlipInterval* iv) {
    for (size_t k = j0; k < j1; ++k) {
      if (fast && !iv) {
        size_t j = k;
        for (; j < j1 && excluded[j] == 0; ++j) {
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
      const uint32_t mask = excluded[k] | (iv ? 1u << iv->wheel : 0u);
      double xi[3];
      const double* Fk = fits.get(mask);
      if (Fk) {
        for (int r = 0; r < 3; ++r) {
          double acc = 0;
          for (int i = 0; i < n; ++i) acc += Fk[r * n + i] * dk[i];
          xi_last[r] = xi[r] = acc;
        }
        k_last = k;
      } else {
        const double scale = k_last == 0 ? 0.0 : (dec.t_s[k] - dec.t_s[k - 1]) / (dec.t_s[k_last] - dec.t_s[k_last - 1]);
        for (int r = 0; r < 3; ++r) xi[r] = xi_last[r] * scale;
        ++res.held_samples;
      }
      if (opt.covariance) {
        Eigen::Matrix3d A, B;
        composeArcJacobians(arc.pose(), Eigen::Vector3d(xi[0], xi[1], xi[2]), A, B);
        if (Fk) {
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
          if (iv) {
            for (int h = 0; h < n; ++h) {
              const double* Fh = fits.get(dec.excluded[k] | (1u << h));
              if (!Fh) continue;
              Eigen::Vector3d diff(-xi[0], -xi[1], -xi[2]);
              for (int i = 0; i < n; ++i) diff += Eigen::Vector3d(Fh[i], Fh[n + i], Fh[2 * n + i]) * dk[i];
              Qxi += iv->wheel_probability[static_cast<size_t>(h)] * diff * diff.transpose();
            }
          }
          P = A * P * A.transpose() + AC_BGt + AC_BGt.transpose() + sr2 * BGBGt + B * Qxi * B.transpose();
          C = AC + sr2 * BG;
        } else {
          P = A * P * A.transpose();
          C = A * C;
        }
        res.covariance[k] = P;
      }
      arc.step(xi[0], xi[1], xi[2]);
      poses[k] = arc.pose();
    }
  };
  if (K < 3) {  // detectSlip: no test
    integrate(1, K, nullptr);
    return;
  }

  // Slip test: the same statistic, threshold, runs, trim and wheel identification as detectSlip.
  const double nn[4] = {nv(0), nv(1), nv(2), nv(3)};
  const double n2[4] = {nn[0] * nn[0], nn[1] * nn[1], nn[2] * nn[2], nn[3] * nn[3]};
  const double var_q = q * q / 6.0;
  const double sr2_slip = sr2;
  const Eigen::Index Ki = static_cast<Eigen::Index>(K);
  std::vector<double> dts;
  const Eigen::Index stride = std::max<Eigen::Index>(1, (Ki - 1) / 4096);
  for (Eigen::Index k = 1; k < Ki; k += stride)
    dts.push_back(dec.t_s[static_cast<size_t>(k)] - dec.t_s[static_cast<size_t>(k - 1)]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
  const double dt_med = dts[dts.size() / 2];
  const Eigen::Index W = std::max<Eigen::Index>(1, std::lround(opt.slip.window_s / dt_med));
  const double z = slipThreshold(opt.slip.false_alarms_per_hour, static_cast<double>(W) * dt_med);
  const double z2 = z * z;
  auto residual = [&](Eigen::Index k) {
    const double* dk = d + 4 * k;
    return excluded[k] ? 0.0 : nn[0] * dk[0] + nn[1] * dk[1] + nn[2] * dk[2] + nn[3] * dk[3];
  };
  auto sampleSignificant = [&](Eigen::Index j) {
    const double* dj = d + 4 * j;
    const double var = var_q + sr2_slip * (n2[0] * dj[0] * dj[0] + n2[1] * dj[1] * dj[1] + n2[2] * dj[2] * dj[2] + n2[3] * dj[3] * dj[3]);
    const double sj = residual(j);
    return sj * sj > z2 * var;
  };
  auto makeInterval = [&](Eigen::Index k1, Eigen::Index k2) {
    return detail::makeSlipInterval(dec, nn, W, Ki, k1, k2, residual, sampleSignificant);
  };

  size_t next = 1;                           // next sample to integrate
  Eigen::Index g_first = -1, g_last = -1;    // pending group of merged runs
  auto finishGroup = [&] {
    SlipInterval iv = makeInterval(g_first, g_last);
    integrate(next, iv.first, nullptr);
    integrate(iv.first, iv.last + 1, opt.exclude_slipping_wheel ? &iv : nullptr);
    next = iv.last + 1;
    res.slips.push_back(std::move(iv));
    g_first = -1;
  };
  double S = 0, Th[4] = {0, 0, 0, 0};
  Eigen::Index run_first = -1;
  std::vector<double> ring(static_cast<size_t>(W), 0.0);
  size_t slot_index = static_cast<size_t>(1 % W);  // k mod W without a division per sample
  for (Eigen::Index k = 1; k < Ki; ++k) {
    const double* dk = d + 4 * k;
    const double sk = residual(k);
    double& slot = ring[slot_index];
    if (++slot_index == static_cast<size_t>(W)) slot_index = 0;
    S += sk - slot;
    slot = sk;
    for (int i = 0; i < 4; ++i) Th[i] += dk[i];
    if (k > W) {
      const double* dw = d + 4 * (k - W);
      for (int i = 0; i < 4; ++i) Th[i] -= dw[i];
    }
    const double var = var_q + sr2_slip * (n2[0] * Th[0] * Th[0] + n2[1] * Th[1] * Th[1] + n2[2] * Th[2] * Th[2] + n2[3] * Th[3] * Th[3]);
    const bool flagged = S * S > z2 * var;
    if (flagged && run_first < 0) run_first = k;
    if ((!flagged || k == Ki - 1) && run_first >= 0) {
      const Eigen::Index last = flagged ? k : k - 1;
      if (g_first >= 0 && run_first - g_last <= W) {
        g_last = last;
      } else {
        if (g_first >= 0) finishGroup();
        g_first = run_first;
        g_last = last;
      }
      run_first = -1;
    }
    if (run_first >= 0) continue;
    if (g_first >= 0) {
      // No later run can merge once a window has passed (its first window would start after g_last + W).
      if (k >= g_last + W) finishGroup();
    } else if (k - W + 2 > static_cast<Eigen::Index>(next)) {
      // Any later interval starts at or after k - W + 2 (trimmed start >= first flagged - W + 1).
      const auto safe = static_cast<size_t>(k - W + 2);
      if (fast && safe == next + 1 && excluded[next] == 0) {
        // One step in the same iteration as the window test: the two dependency chains overlap.
        const double* dj = d + 4 * next;
        const double x0 = F[0] * dj[0] + F[1] * dj[1] + F[2] * dj[2] + F[3] * dj[3];
        const double x1 = F[4] * dj[0] + F[5] * dj[1] + F[6] * dj[2] + F[7] * dj[3];
        const double x2 = F[8] * dj[0] + F[9] * dj[1] + F[10] * dj[2] + F[11] * dj[3];
        arc.step(x0, x1, x2);
        poses[next] = arc.pose();
        xi_last[0] = x0;
        xi_last[1] = x1;
        xi_last[2] = x2;
        k_last = next;
      } else {
        integrate(next, safe, nullptr);
      }
      next = safe;
    }
  }
  if (g_first >= 0) finishGroup();
  integrate(next, K, nullptr);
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
