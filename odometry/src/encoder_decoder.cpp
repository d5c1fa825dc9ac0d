#include <omniloc/odometry/encoder_decoder.h>

#include <omniloc/odometry/travel_model.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Cholesky>
#include <fmt/format.h>
#include <fmt/os.h>

namespace omniloc::odometry {

int64_t countDelta(int64_t a, int64_t b, int bits) {
  if (bits == 0) {
    int64_t d = 0;  // a difference beyond int64 saturates (a jump at any rate)
    if (__builtin_sub_overflow(b, a, &d)) d = b > a ? INT64_MAX : INT64_MIN;
    return d;
  }
  const uint64_t modulus = uint64_t{1} << bits;
  const uint64_t d = (static_cast<uint64_t>(b) - static_cast<uint64_t>(a)) & (modulus - 1);
  return d >= modulus / 2 ? static_cast<int64_t>(d) - static_cast<int64_t>(modulus)
                          : static_cast<int64_t>(d);
}

Eigen::MatrixXd wheelIncrements(const data::EncoderLog& log, const data::Platform& platform) {
  const double rad_per_count = platform.radPerCount();
  Eigen::MatrixXd dtheta = Eigen::MatrixXd::Zero(log.wheel_count, static_cast<Eigen::Index>(log.size()));
  for (size_t k = 1; k < log.size(); ++k)
    for (int i = 0; i < log.wheel_count; ++i)
      dtheta(i, static_cast<Eigen::Index>(k)) =
          rad_per_count * static_cast<double>(countDelta(log.at(k - 1, i), log.at(k, i), platform.encoder_bits));
  return dtheta;
}

const char* toString(GlitchKind kind) {
  switch (kind) {
    case GlitchKind::kTimeRepeat: return "time_repeat";
    case GlitchKind::kTimeBackwards: return "time_backwards";
    case GlitchKind::kJump: return "jump";
    case GlitchKind::kStuck: return "stuck";
  }
  return "?";
}

void writeGlitchesCsv(const std::vector<Glitch>& glitches, const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("sample,last_sample,kind,wheel,detail\n");
  for (const Glitch& g : glitches)
    f.print("{},{},{},{},\"{}\"\n", g.sample, g.last_sample, toString(g.kind), g.wheel + 1, g.detail);
}

namespace {

// Row i: wheel i's angle increment predicted from the others by the least-squares rigid
// motion fitted to them (zero in column i); empty when N < 4.
Eigen::MatrixXd leaveOneOutPredictors(const Eigen::MatrixX3d& J) {
  const Eigen::Index n = J.rows();
  if (n < 4) return {};
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::MatrixX3d Jo(n - 1, 3);
    for (Eigen::Index l = 0, r = 0; l < n; ++l)
      if (l != i) Jo.row(r++) = J.row(l);
    const Eigen::Matrix3Xd pinv = (Jo.transpose() * Jo).ldlt().solve(Jo.transpose());
    const Eigen::RowVectorXd row = J.row(i) * pinv;
    for (Eigen::Index l = 0, r = 0; l < n; ++l)
      if (l != i) P(i, l) = row(r++);
  }
  return P;
}

#if defined(__SSE2__)
// The 4-wheel decode of one sample in two SSE2 lanes pairs, the same numbers as the scalar
// path: the difference modulo 2^bits sign-extended as (d ^ h) - h (h = 2^(bits-1)), then
// converted exactly to double by the magic-number trick (valid for |d| < 2^51: bits <= 52).
class FourWheels {
 public:
  FourWheels(int bits, double q)
      : mask_(_mm_set1_epi64x(static_cast<int64_t>((uint64_t{1} << bits) - 1))),
        half_(_mm_set1_epi64x(int64_t{1} << (bits - 1))),
        magic_i_(_mm_set1_epi64x(0x4338000000000000)),
        magic_(_mm_set1_pd(6755399441055744.0)),  // 1.5 * 2^52
        q_(_mm_set1_pd(q)),
        abs_(_mm_castsi128_pd(_mm_set1_epi64x(INT64_MAX))) {}
  [[gnu::always_inline]] void decode(const int64_t* ta, const int64_t* tb, double max_counts, double* dj,
                                     uint32_t& zero, uint32_t& over) const {
    const __m128d f01 = counts(ta, tb), f23 = counts(ta + 2, tb + 2);
    _mm_storeu_pd(dj, _mm_mul_pd(q_, f01));
    _mm_storeu_pd(dj + 2, _mm_mul_pd(q_, f23));
    const __m128d z = _mm_setzero_pd(), m = _mm_set1_pd(max_counts);
    zero = static_cast<uint32_t>(_mm_movemask_pd(_mm_cmpeq_pd(f01, z)) | _mm_movemask_pd(_mm_cmpeq_pd(f23, z)) << 2);
    over = static_cast<uint32_t>(_mm_movemask_pd(_mm_cmplt_pd(m, _mm_and_pd(f01, abs_))) |
                                 _mm_movemask_pd(_mm_cmplt_pd(m, _mm_and_pd(f23, abs_))) << 2);
  }

 private:
  [[gnu::always_inline]] __m128d counts(const int64_t* ta, const int64_t* tb) const {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ta));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(tb));
    const __m128i d = _mm_sub_epi64(_mm_xor_si128(_mm_and_si128(_mm_sub_epi64(b, a), mask_), half_), half_);
    return _mm_sub_pd(_mm_castsi128_pd(_mm_add_epi64(d, magic_i_)), magic_);
  }
  __m128i mask_, half_, magic_i_;
  __m128d magic_, q_, abs_;
};
#endif

}  // namespace

DecodedEncoders decodeEncoders(const data::EncoderLog& log, const data::Platform& platform,
                               const DecodeOptions& options) {
  DecodedEncoders out;
  decodeEncoders(log, platform, options, out);
  return out;
}

void decodeEncoders(const data::EncoderLog& log, const data::Platform& platform, const DecodeOptions& options,
                    DecodedEncoders& out) {
  const int n = log.wheel_count;
  if (n > 32) throw std::invalid_argument("decodeEncoders: at most 32 wheels");
  const double q = platform.radPerCount();
  const Eigen::MatrixXd predict = leaveOneOutPredictors(data::wheelJacobian(platform.layout()));
  out.glitches.clear();
  if (log.size() == 0) {
    out.t_s.clear();
    out.source_sample.clear();
    out.dtheta.resize(n, 0);
    out.excluded.clear();
    return;
  }

  // One pass: time rule, increments, jumps, stuck runs. Storage sized for every sample (every
  // element is written below), shrunk at the end if samples were dropped.
  const size_t L = log.size();
  out.t_s.resize(L);
  out.source_sample.resize(L);
  out.dtheta.resize(n, static_cast<Eigen::Index>(L));
  out.excluded.resize(L);
  out.t_s[0] = log.t_encoder_s[0];
  out.source_sample[0] = 0;
  out.dtheta.col(0).setZero();
  out.excluded[0] = 0;
  const std::vector<size_t>& keep = out.source_sample;

  // Pass 2: increments, jumps, stuck runs.
  std::vector<Eigen::Index> run_start(static_cast<size_t>(n), -1);
  std::vector<double> run_predicted(static_cast<size_t>(n), 0.0);
  auto closeRun = [&](int i, Eigen::Index last) {
    const auto ui = static_cast<size_t>(i);
    if (run_start[ui] >= 0 && std::abs(run_predicted[ui]) > options.stuck_min_counts * q) {
      for (Eigen::Index j = run_start[ui]; j <= last && !options.report_only; ++j)
        out.excluded[static_cast<size_t>(j)] |= 1u << i;
      out.glitches.push_back({GlitchKind::kStuck, keep[static_cast<size_t>(run_start[ui])],
                              keep[static_cast<size_t>(last)], i,
                              fmt::format("counter unchanged while the other wheels turn it by {:.1f} counts{}",
                                          run_predicted[ui] / q, options.report_only ? "" : ": wheel excluded over the run")});
    }
    run_start[ui] = -1;
    run_predicted[ui] = 0.0;
  };
  const int bits = platform.encoder_bits;
  const int shift = bits == 0 ? 0 : 64 - bits;
  const double counts_per_s = options.max_wheel_rate_rad_s / q;
  const bool stuck_test = predict.size() > 0;
  uint32_t open_runs = 0;  // bit i: wheel i is in a run of unchanged counts
  const int64_t* ticks = log.ticks.data();
  double* dth = out.dtheta.data();
  Eigen::Index j = 0;  // last accepted sample
  size_t a = 0;        // its index in the log
  auto jump = [&](size_t b, int i, int64_t d, double dt, double* dj, uint32_t& ex) {
    out.glitches.push_back({GlitchKind::kJump, b, b, i,
                            fmt::format("{} counts in {:.6f} s ({:.1f} rad/s > {} rad/s){}", d, dt,
                                        static_cast<double>(d) * q / dt, options.max_wheel_rate_rad_s,
                                        options.report_only ? "" : ": increment excluded")});
    if (!options.report_only) {
      ex |= 1u << i;
      dj[i] = 0.0;
    }
  };
  auto timeGlitch = [&](size_t b, double t, double t_last) __attribute__((noinline)) {
    out.glitches.push_back({t == t_last ? GlitchKind::kTimeRepeat : GlitchKind::kTimeBackwards, b, b, -1,
                            fmt::format("t = {:.6f} s after {:.6f} s: sample dropped", t, t_last)});
  };
  // Stuck-run bookkeeping of sample j (rare: a zero increment or an open run), out of line.
  auto stuck = [&](uint32_t zero, uint32_t ex) __attribute__((noinline)) {
    zero &= ~ex;
    for (int i = 0; i < n; ++i) {
      const uint32_t bit = 1u << i;
      if (!(zero & bit)) {
        if (open_runs & bit) closeRun(i, j - 1);
        open_runs &= ~bit;
        continue;
      }
      open_runs |= bit;
      if (run_start[static_cast<size_t>(i)] < 0) run_start[static_cast<size_t>(i)] = j;
      const bool others_move = (ex & ~bit) == 0 && (zero & ~bit) == 0;
      if (others_move) run_predicted[static_cast<size_t>(i)] += predict.row(i).dot(out.dtheta.col(j));
    }
  };
  // kFour: 4 wheels and a wrapping counter (the common case), unrolled with one jump branch
  // per sample; otherwise a loop over the runtime wheel count. Same arithmetic either way.
  // Raw output pointers and the last time in locals: the stores cannot alias them.
  // countDelta for bits != 0, inline for the hot loops: difference modulo 2^bits, sign-extended.
  auto sext = [shift](int64_t b, int64_t a) {
    return static_cast<int64_t>((static_cast<uint64_t>(b) - static_cast<uint64_t>(a)) << shift) >> shift;
  };
#if defined(__SSE2__)
  const bool sse2 = bits > 0 && bits <= 52;
  const FourWheels four(sse2 ? bits : 16, q);
#endif
  auto pass = [&]<bool kFour>() {
    constexpr int kN = kFour ? 4 : 0;
    const int nw = kFour ? kN : n;
    double* ts = out.t_s.data();
    size_t* src = out.source_sample.data();
    uint32_t* exv = out.excluded.data();
    const double* tlog = log.t_encoder_s.data();
    double t_last = ts[0];
    Eigen::Index jl = j;  // j and a in locals (the size_t stores could alias them)
    size_t al = a;
    for (size_t b = 1; b < L; ++b) {
      const double t = tlog[b];
      if (!(t > t_last)) [[unlikely]] {
        timeGlitch(b, t, t_last);
        continue;
      }
      ++jl;
      ts[jl] = t;
      src[jl] = b;
      const double dt = t - t_last;
      t_last = t;
      const double max_counts = counts_per_s * dt;
      const int64_t* ta = ticks + al * static_cast<size_t>(nw);
      const int64_t* tb = ticks + b * static_cast<size_t>(nw);
      double* dj = dth + jl * nw;
      uint32_t ex = 0, zero = 0;
      if constexpr (kFour) {
        uint32_t over = 0;
#if defined(__SSE2__)
        if (sse2) {
          four.decode(ta, tb, max_counts, dj, zero, over);
        } else
#endif
        {
          for (int i = 0; i < 4; ++i) {
            const double dd = static_cast<double>(sext(tb[i], ta[i]));
            dj[i] = q * dd;
            zero |= static_cast<uint32_t>(dd == 0.0) << i;
            over |= static_cast<uint32_t>(std::abs(dd) > max_counts) << i;
          }
        }
        if (over) [[unlikely]] {
          for (int i = 0; i < 4; ++i)
            if (over & (1u << i)) jump(b, i, sext(tb[i], ta[i]), dt, dj, ex);
        }
      } else {
        for (int i = 0; i < nw; ++i) {
          int64_t d = 0;
          if (bits != 0)
            d = sext(tb[i], ta[i]);
          else if (__builtin_sub_overflow(tb[i], ta[i], &d))
            d = tb[i] > ta[i] ? INT64_MAX : INT64_MIN;  // beyond int64: saturated, a jump at any rate
          const double dd = static_cast<double>(d);
          dj[i] = q * dd;
          zero |= static_cast<uint32_t>(d == 0) << i;
          if (std::abs(dd) > max_counts) [[unlikely]] jump(b, i, d, dt, dj, ex);
        }
      }
      exv[jl] = ex;
      al = b;
      if (!stuck_test || (zero | open_runs) == 0) [[likely]] continue;
      j = jl;
      stuck(zero, ex);
    }
    j = jl;
    a = al;
  };
  if (n == 4 && bits != 0) pass.template operator()<true>();
  else pass.template operator()<false>();
  const Eigen::Index K = j + 1;
  for (int i = 0; i < n && predict.size() > 0; ++i) closeRun(i, K - 1);
  if (static_cast<size_t>(K) < L) {
    out.t_s.resize(static_cast<size_t>(K));
    out.source_sample.resize(static_cast<size_t>(K));
    out.excluded.resize(static_cast<size_t>(K));
    out.dtheta.conservativeResize(n, K);
  }
  std::stable_sort(out.glitches.begin(), out.glitches.end(),
                   [](const Glitch& a, const Glitch& b) { return a.sample < b.sample; });
  if (platform.hasTravelModel()) {
    TravelModel model(platform);
    model.applyAll(out.t_s, out.dtheta);
  }
}

}  // namespace omniloc::odometry
