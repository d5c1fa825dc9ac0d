#include <omniloc/odometry/encoder_decoder.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <fmt/format.h>
#include <fmt/os.h>

namespace omniloc::odometry {

int64_t countDelta(int64_t a, int64_t b, int bits) {
  if (bits == 0) return b - a;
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

}  // namespace

DecodedEncoders decodeEncoders(const data::EncoderLog& log, const data::Platform& platform,
                               const DecodeOptions& options) {
  const int n = log.wheel_count;
  if (n > 32) throw std::invalid_argument("decodeEncoders: at most 32 wheels");
  const double q = platform.radPerCount();
  const Eigen::MatrixXd predict = leaveOneOutPredictors(data::wheelJacobian(platform.layout()));
  DecodedEncoders out;
  out.glitches.reserve(16);
  if (log.size() == 0) return out;

  // Pass 1: accepted samples (time rule).
  std::vector<size_t> keep;
  keep.reserve(log.size());
  keep.push_back(0);
  for (size_t k = 1; k < log.size(); ++k) {
    const double t_last = log.t_encoder_s[keep.back()], t = log.t_encoder_s[k];
    if (t > t_last) {
      keep.push_back(k);
    } else {
      out.glitches.push_back({t == t_last ? GlitchKind::kTimeRepeat : GlitchKind::kTimeBackwards, k, k, -1,
                              fmt::format("t = {:.6f} s after {:.6f} s: sample dropped", t, t_last)});
    }
  }
  const auto K = static_cast<Eigen::Index>(keep.size());
  out.source_sample = keep;
  out.t_s.resize(keep.size());
  for (size_t j = 0; j < keep.size(); ++j) out.t_s[j] = log.t_encoder_s[keep[j]];
  out.dtheta.setZero(n, K);
  out.excluded.assign(keep.size(), 0u);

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
  for (Eigen::Index j = 1; j < K; ++j) {
    const size_t a = keep[static_cast<size_t>(j - 1)], b = keep[static_cast<size_t>(j)];
    const double dt = log.t_encoder_s[b] - log.t_encoder_s[a];
    const double max_counts = options.max_wheel_rate_rad_s * dt / q;
    uint32_t& ex = out.excluded[static_cast<size_t>(j)];
    for (int i = 0; i < n; ++i) {
      const int64_t d = countDelta(log.at(a, i), log.at(b, i), platform.encoder_bits);
      const bool jump = std::abs(static_cast<double>(d)) > max_counts;
      if (jump)
        out.glitches.push_back({GlitchKind::kJump, b, b, i,
                                fmt::format("{} counts in {:.6f} s ({:.1f} rad/s > {} rad/s){}", d, dt,
                                            static_cast<double>(d) * q / dt, options.max_wheel_rate_rad_s,
                                            options.report_only ? "" : ": increment excluded")});
      if (jump && !options.report_only) {
        ex |= 1u << i;
      } else {
        out.dtheta(i, j) = q * static_cast<double>(d);
      }
    }
    if (predict.size() == 0) continue;
    for (int i = 0; i < n; ++i) {
      const bool zero = out.dtheta(i, j) == 0.0 && !(ex & (1u << i));
      if (!zero) {
        closeRun(i, j - 1);
        continue;
      }
      if (run_start[static_cast<size_t>(i)] < 0) run_start[static_cast<size_t>(i)] = j;
      bool others_move = (ex & ~(1u << i)) == 0;
      for (int l = 0; l < n && others_move; ++l) others_move = l == i || out.dtheta(l, j) != 0.0;
      if (others_move) run_predicted[static_cast<size_t>(i)] += predict.row(i).dot(out.dtheta.col(j));
    }
  }
  for (int i = 0; i < n && predict.size() > 0; ++i) closeRun(i, K - 1);
  std::stable_sort(out.glitches.begin(), out.glitches.end(),
                   [](const Glitch& a, const Glitch& b) { return a.sample < b.sample; });
  return out;
}

}  // namespace omniloc::odometry
