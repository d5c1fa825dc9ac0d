#include <omniloc/odometry/odometry.h>

#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/twist_solver.h>

#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/os.h>

// On x86-64 the fused pass is also compiled for x86-64-v3 (AVX2: 4-wide batched increments)
// and picked at load time by CPU; no FMA contraction in this library (CMakeLists.txt), so
// both clones give the same bits. -DOMNILOC_NO_TARGET_CLONES builds the baseline only.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && !defined(OMNILOC_NO_TARGET_CLONES)
#define OMNILOC_X86_64_V3_CLONE __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define OMNILOC_X86_64_V3_CLONE
#endif

namespace omniloc::odometry {

namespace {

using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 32>;  // on the stack (N <= 32)

// Dead reckoning of decoded samples in order, the per-sample step of both passes: the
// least-squares fit to the wheels not excluded (held twist if they do not determine the
// motion), the covariance recursion of odometry.h, the exact-arc step.
class Integration {
 public:
  Integration(const data::Platform& platform, const DecodedEncoders& dec, const OdometryOptions& opt,
              OdometryResult& res)
      : dec_(dec),
        res_(res),
        fits_(data::wheelJacobian(platform.layout())),
        n_(static_cast<int>(dec.dtheta.rows())),
        covariance_(opt.covariance),
        posterior_mean_(opt.slip_refit == OdometryOptions::SlipRefit::kPosteriorMean),
        var_w_(platform.radPerCount() * platform.radPerCount() / 6.0),
        sr2_(opt.slip.radius_tolerance * opt.slip.radius_tolerance),
        C_(Mat3X::Zero(3, n_)),
        E_(Mat3X::Zero(3, n_)),
        d_(dec.dtheta.data()),
        excluded_(dec.excluded.data()) {
    const size_t K = dec.size();
    res.trajectory.t_s = dec.t_s;
    res.trajectory.T_world_body.resize(K);
    res.covariance.resize(opt.covariance ? K : 0);
    poses_ = res.trajectory.T_world_body.data();
    if (K == 0) return;
    poses_[0] = arc_.pose();
    if (covariance_) res.covariance[0].setZero();
    const Eigen::Matrix3Xd* P0 = fits_.pinv(0);
    fast_ = n_ == 4 && P0 != nullptr && !covariance_;
    if (P0 && n_ == 4)
      for (int r = 0; r < 3; ++r)
        for (int i = 0; i < 4; ++i) F_[r * 4 + i] = (*P0)(r, i);
  }

  // Samples [j0, j1), all inside `iv` or outside any interval (nullptr). Inside, the wheel is
  // excluded (or the posterior mean taken) when `exclude`; else plain least squares, with the
  // covariance still spread over the interval's hypotheses (Q_s).
  void run(size_t j0, size_t j1, const SlipInterval* iv, bool exclude = true) {
    for (size_t k = j0; k < j1; ++k) {
      if (fast_ && (!iv || !exclude)) {  // tight loop while all four wheels are valid (no covariance)
        Quiet q = quiet();
        size_t j = k;
        for (; j < j1 && excluded_[j] == 0; ++j) q.step(j);
        if (j > k) {
          resume(q, j - 1);
          k = j - 1;
          continue;
        }
      }
      step(k, iv, exclude);
    }
    if (iv && covariance_) foldHypotheses(*iv);
  }
  // The all-wheels step (fast() only) on a copy of the state that the compiler can keep in
  // registers (the members may alias the pose stores): quiet(), Quiet::step()..., resume().
  // Batched: increments() of up to kBlock samples (independent: vectorised), then apply() in order.
  static constexpr int kBlock = 128;
  struct Increments {
    double bx[kBlock], by[kBlock], a[kBlock], ca[kBlock], sa[kBlock];
  };
  struct Quiet {
    ArcIntegrator arc;
    double F[12];
    const double* d;
    mrpt::math::TPose2D* poses;
    // xi = J^+ dtheta of one sample (F row-major 3 x 4).
    [[gnu::always_inline]] static void twist(const double* __restrict F, const double* __restrict dk, double& x0, double& x1,
                                              double& x2) {
      x0 = F[0] * dk[0] + F[1] * dk[1] + F[2] * dk[2] + F[3] * dk[3];
      x1 = F[4] * dk[0] + F[5] * dk[1] + F[6] * dk[2] + F[7] * dk[3];
      x2 = F[8] * dk[0] + F[9] * dk[1] + F[10] * dk[2] + F[11] * dk[3];
    }
    [[gnu::always_inline]] void step(size_t k) {
      double x0, x1, x2;
      twist(F, d + 4 * k, x0, x1, x2);
      arc.step(x0, x1, x2);
      poses[k] = arc.pose();
    }
    // ArcIntegrator::increment of samples j0 .. j0 + m - 1 (m <= kBlock) into v.
    [[gnu::always_inline]] void increments(size_t j0, int m, Increments& v) const { batch(d + 4 * j0, F, m, v); }
    [[gnu::always_inline]] static void batch(const double* __restrict d, const double* __restrict F, int m, Increments& __restrict v) {
      for (int i = 0; i < m; ++i) {
        double x0, x1, x2, s_a, c_a;
        twist(F, d + 4 * i, x0, x1, x2);
        se2::vSeries(x2, s_a, c_a);
        const ArcIntegrator::Increment u = ArcIntegrator::fromTerms(x0, x1, x2, s_a, c_a);
        v.bx[i] = u.bx, v.by[i] = u.by, v.a[i] = u.a, v.ca[i] = u.ca, v.sa[i] = u.sa;
      }
      for (int i = 0; i < m; ++i) {  // beyond the series (rare): exact terms
        if (v.a[i] * v.a[i] < se2::kSeriesMaxA2) [[likely]] continue;
        double x0, x1, x2;
        twist(F, d + 4 * i, x0, x1, x2);
        const ArcIntegrator::Increment u = ArcIntegrator::increment(x0, x1, x2);
        v.bx[i] = u.bx, v.by[i] = u.by, v.a[i] = u.a, v.ca[i] = u.ca, v.sa[i] = u.sa;
      }
    }
    [[gnu::always_inline]] void apply(const Increments& v, int i, size_t k) {
      arc.apply({v.bx[i], v.by[i], v.a[i], v.ca[i], v.sa[i]});
      poses[k] = arc.pose();
    }
  };
  Quiet quiet() const {
    Quiet q{arc_, {}, d_, poses_};
    std::copy(F_, F_ + 12, q.F);
    return q;
  }
  // Takes the state back after Quiet steps, the last at sample k_last.
  void resume(const Quiet& q, size_t k_last) {
    arc_ = q.arc;
    Quiet::twist(F_, d_ + 4 * k_last, xi_last_[0], xi_last_[1], xi_last_[2]);
    k_last_ = k_last;
  }
  bool fast() const { return fast_; }

 private:
  void step(size_t k, const SlipInterval* iv, bool exclude) {
    const int n = n_;
    const double* dk = d_ + static_cast<size_t>(n) * k;
    const bool refit = iv && exclude;
    const uint32_t mask = excluded_[k] | (refit ? 1u << iv->wheel : 0u);
    double xi[3];
    // Column-major 3 x N (twist_solver.h).
    const double* Fk = refit && posterior_mean_ ? posteriorMeanFit(*iv, excluded_[k]) : fit(mask);
    if (Fk) {
      for (int r = 0; r < 3; ++r) {
        double acc = 0;
        for (int i = 0; i < n; ++i) acc += Fk[3 * i + r] * dk[i];
        xi_last_[r] = xi[r] = acc;
      }
      k_last_ = k;
    } else {  // hold the last fitted twist (zero before the first fit)
      const std::vector<double>& t = dec_.t_s;
      const double scale = k_last_ == 0 ? 0.0 : (t[k] - t[k - 1]) / (t[k_last_] - t[k_last_ - 1]);
      for (int r = 0; r < 3; ++r) xi[r] = xi_last_[r] * scale;
      ++res_.held_samples;
    }
    if (covariance_) {
      Eigen::Matrix3d A, B;
      composeArcJacobians(arc_.pose(), Eigen::Vector3d(xi[0], xi[1], xi[2]), A, B);
      if (Fk) {
        // Column sums instead of dynamic-size products: no heap in the loop.
        Eigen::Matrix3d Qxi = Eigen::Matrix3d::Zero(), AC_BGt = Eigen::Matrix3d::Zero(),
                        BGBGt = Eigen::Matrix3d::Zero();
        Mat3X BG(3, n);
        const Mat3X AC = A * C_;
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector3d Fi(Fk[3 * i], Fk[3 * i + 1], Fk[3 * i + 2]);
          Qxi.noalias() += var_w_ * Fi * Fi.transpose();
          BG.col(i) = B * Fi * dk[i];
          AC_BGt.noalias() += AC.col(i) * BG.col(i).transpose();
          BGBGt.noalias() += BG.col(i) * BG.col(i).transpose();
        }
        // Pose error under "wheel h slipped", one hypothesis for the whole interval (Q_s):
        // e_h' = A e_h + B (xi^(-h) - xi).
        if (iv)
          for (int h = 0; h < n; ++h) {
            Eigen::Vector3d diff = Eigen::Vector3d::Zero();
            if (const double* Fh = fit(excluded_[k] | (1u << h))) {
              diff = Eigen::Vector3d(-xi[0], -xi[1], -xi[2]);
              for (int i = 0; i < n; ++i) diff += Eigen::Vector3d(Fh[3 * i], Fh[3 * i + 1], Fh[3 * i + 2]) * dk[i];
            }
            E_.col(h) = A * E_.col(h) + B * diff;
          }
        P_ = A * P_ * A.transpose() + AC_BGt + AC_BGt.transpose() + sr2_ * BGBGt + B * Qxi * B.transpose();
        C_ = AC + sr2_ * BG;
      } else {
        P_ = A * P_ * A.transpose();  // held twist: no wheel information (uncertainty not modelled)
        C_ = A * C_;
        if (iv) E_ = A * E_;
      }
      res_.covariance[k] = iv ? P_ + hypothesisSpread(*iv) : P_;
    }
    arc_.step(xi[0], xi[1], xi[2]);
    poses_[k] = arc_.pose();
  }

  // Q_s of odometry.h: sum_h p_h e_h e_h^T over the interval so far.
  Eigen::Matrix3d hypothesisSpread(const SlipInterval& iv) const {
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    for (int h = 0; h < n_; ++h)
      if (const double ph = probability(iv, h); ph > 0) S.noalias() += ph * E_.col(h) * E_.col(h).transpose();
    return S;
  }
  // At the interval's end its spread joins the state covariance (propagated from then on).
  void foldHypotheses(const SlipInterval& iv) {
    P_ += hypothesisSpread(iv);
    E_.setZero();
  }
  static double probability(const SlipInterval& iv, int h) {
    return iv.wheel_probability.empty() ? (h == iv.wheel) : iv.wheel_probability[static_cast<size_t>(h)];
  }

  // J_m^+ of twist_solver.h (column-major), nullptr when the wheels left do not determine the motion.
  const double* fit(uint32_t mask) {
    const Eigen::Matrix3Xd* P = fits_.pinv(mask);
    return P ? P->data() : nullptr;
  }

  // sum_h p_h J_(m+h)^+ over the hypotheses whose fit exists (p renormalised over them), for
  // the glitch mask m; cached per interval and mask. nullptr when no hypothesis has a fit.
  const double* posteriorMeanFit(const SlipInterval& iv, uint32_t glitches) {
    if (mean_F_.size() && iv.first == mean_first_ && iv.last == mean_last_ && glitches == mean_mask_)
      return mean_valid_ ? mean_F_.data() : nullptr;
    mean_first_ = iv.first, mean_last_ = iv.last, mean_mask_ = glitches;
    mean_F_.assign(static_cast<size_t>(3 * n_), 0.0);
    double total = 0;
    for (int h = 0; h < n_; ++h) {
      const double ph = probability(iv, h);
      const double* Fh = ph > 0 ? fit(glitches | (1u << h)) : nullptr;
      if (!Fh) continue;
      for (size_t j = 0; j < mean_F_.size(); ++j) mean_F_[j] += ph * Fh[j];
      total += ph;
    }
    mean_valid_ = total > 0;
    for (double& v : mean_F_) v /= mean_valid_ ? total : 1.0;
    return mean_valid_ ? mean_F_.data() : nullptr;
  }

  const DecodedEncoders& dec_;
  OdometryResult& res_;
  MaskedTwistSolver fits_;
  int n_;
  bool covariance_, posterior_mean_, fast_ = false;
  size_t mean_first_ = 0, mean_last_ = 0;  // the interval of mean_F_ (the fused pass's are temporaries)
  uint32_t mean_mask_ = 0;
  bool mean_valid_ = false;
  std::vector<double> mean_F_;
  double var_w_, sr2_;
  ArcIntegrator arc_{{0, 0, 0}};
  Eigen::Matrix3d P_ = Eigen::Matrix3d::Zero();
  Mat3X C_;
  Mat3X E_;  // inside a slip interval: the pose error e_h under each hypothesis "wheel h slipped"
  double xi_last_[3] = {0, 0, 0};  // last fitted increment, at sample k_last_
  size_t k_last_ = 0;
  double F_[12] = {};  // J^+ of all four wheels, row-major
  const double* d_;
  const uint32_t* excluded_;
  mrpt::math::TPose2D* poses_ = nullptr;
};

// Slip handling of odometry.h: the interval's wheel excluded when its confidence is enough.
bool excludes(const OdometryOptions& opt, const SlipInterval& iv) {
  return opt.exclude_slipping_wheel && iv.confidence >= opt.exclude_min_confidence;
}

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
  res.slips.clear();
  res.held_samples = 0;
  res.slip_noise = SlipNoiseModel{};
  if (opt.slip.enabled && log.wheel_count == 4) res.slips = detectSlip(dec, platform, opt.slip, &res.slip_noise);
  if (opt.identify_slip_wheels && !res.slips.empty()) opt.identify_slip_wheels(dec, res.slips);
  Integration integ(platform, dec, opt, res);
  // Slip intervals are sorted and disjoint.
  size_t next = 1;
  for (const SlipInterval& iv : res.slips) {
    integ.run(next, iv.first, nullptr);
    integ.run(iv.first, iv.last + 1, opt.exclude_slipping_wheel ? &iv : nullptr, excludes(opt, iv));
    next = iv.last + 1;
  }
  if (dec.size() > 0) integ.run(next, dec.size(), nullptr);
}

OMNILOC_X86_64_V3_CLONE void fusedOdometry(const data::Platform& platform, const data::EncoderLog& log, const OdometryOptions& opt,
                   OdometryResult& res) {
  // A whole-recording wheel identification hook (camera twist) renames the wheels of every
  // interval: it must run before integrating when the slipping wheel is excluded; otherwise the
  // wheel does not enter the integration and the hook runs at the end.
  if (log.wheel_count != 4 || !opt.slip.enabled || (opt.identify_slip_wheels && opt.exclude_slipping_wheel)) {
    robustOdometry(platform, log, opt, res);
    return;
  }
  decodeEncoders(log, platform, opt.decode, res.decoded);
  const DecodedEncoders& dec = res.decoded;
  const size_t K = dec.size();
  const Eigen::VectorXd nv = nullVector(data::wheelJacobian(platform.layout()));  // throws like detectSlip
  res.slips.clear();
  res.held_samples = 0;
  Integration integ(platform, dec, opt, res);
  if (K == 0) return;
  if (K < 3) {  // detectSlip: no test
    res.slip_noise = SlipNoiseModel{};
    integ.run(1, K, nullptr);
    return;
  }

  // Slip test of detectSlip; integration one window behind it.
  res.slip_noise = slipNoiseModel(dec, platform, opt.slip);
  detail::WindowTest test(dec, nv, res.slip_noise, opt.slip);
  detail::RunGrouper groups(test.W);
  const Eigen::Index W = test.W, Ki = static_cast<Eigen::Index>(K);
  const bool fast = integ.fast();
  const uint32_t* excluded = dec.excluded.data();
  size_t next = 1;  // next sample to integrate
  Integration::Increments inc;
  for (Eigen::Index k = 1; k < Ki; ++k) {
    bool pushed = false, flagged = false;
    if (fast && groups.idle()) {
      // Quiet stretch (no group open, all wheels valid), block by block: window k tested, then
      // sample k - W + 1 integrated, on local copies, until a window is flagged (pushed) or
      // window k needs the general path below (not pushed); the last window goes there (at_end).
      const detail::WindowTest t = test;
      detail::WindowTest::Sums sums = test.sums;
      Integration::Quiet q = integ.quiet();
      const size_t next0 = next;
      while (k < Ki - 1 && k - W + 1 <= static_cast<Eigen::Index>(next)) {
        Eigen::Index ke = std::min<Eigen::Index>(k + Integration::kBlock, Ki - 1);
        for (Eigen::Index e = std::min(k, static_cast<Eigen::Index>(next)); e < ke; ++e)
          if (excluded[e] != 0) ke = e;
        if (ke <= k) break;
        // Samples next .. ke - W are integrated in this block (fewer than kBlock).
        const Eigen::Index m = std::max<Eigen::Index>(0, ke - W + 1 - static_cast<Eigen::Index>(next));
        q.increments(next, static_cast<int>(m), inc);
        int i = 0;
        for (; k < ke; ++k) {
          if (t.push(sums, k)) {
            pushed = flagged = true;
            break;
          }
          if (k - W + 1 == static_cast<Eigen::Index>(next)) q.apply(inc, i++, next++);
        }
        if (pushed) break;
      }
      test.sums = sums;
      if (next > next0) integ.resume(q, next - 1);
    }
    if (!pushed) flagged = test.push(k);
    if (groups.push(k, flagged, k == Ki - 1)) {
      SlipInterval iv = detail::makeSlipInterval(dec, test, Ki, groups.first(), groups.last());
      integ.run(next, iv.first, nullptr);
      integ.run(iv.first, iv.last + 1, opt.exclude_slipping_wheel ? &iv : nullptr, excludes(opt, iv));
      next = iv.last + 1;
      res.slips.push_back(std::move(iv));
    }
    if (!groups.idle() || k - W + 2 <= static_cast<Eigen::Index>(next)) continue;
    // Any later interval starts at or after k - W + 2 (trimmed start >= first flagged - W + 1).
    integ.run(next, static_cast<size_t>(k - W + 2), nullptr);
    next = static_cast<size_t>(k - W + 2);
  }
  integ.run(next, K, nullptr);
  if (opt.identify_slip_wheels && !res.slips.empty()) opt.identify_slip_wheels(dec, res.slips);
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
