#pragma once
// Seeded generator of encoder logs with known slip (until the simulator lands): a smooth body
// twist (sums of sinusoids), the true trajectory integrated with 10 exact arcs per sample,
// wheel angles of the *actual* wheels (radius r_i (1 + eps_i), eps_i ~ N(0, radius_sigma^2)),
// floor-quantised to counts with a random phase, an arbitrary start value and wrap at
// encoder_bits. Inside a slip event wheel `wheel` turns at rate_scale * rigid rate +
// extra_rate_rad_s (spin: extra != 0; skid: rate_scale < 1) while the body follows the twist.
// No gtest dependency (benchmarks use it too).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace omniloc::test {

struct SlipEvent {
  double t_start_s = 0, t_end_s = 0;
  int wheel = 0;  // 0-based
  double rate_scale = 1.0;
  double extra_rate_rad_s = 0.0;
};

struct SimOptions {
  double duration_s = 60.0;
  double rate_hz = 100.0;
  int substeps = 10;
  double radius_sigma = 0.01;  // actual radius deviation, 1 sigma (relative)
  double speed_m_s = 0.4;      // amplitude scale of vx, vy
  double yaw_rate_rad_s = 0.4; // amplitude scale of omega
  unsigned seed = 1;
  std::vector<SlipEvent> slips;
  // Eccentric wheels or roller ripple: the encoder reads u - ripple_rad sin(ripple_harmonic u +
  // psi_i) for a rolled angle u (harmonic 1: an eccentric wheel; the roller count: ripple; psi_i
  // uniform, from a second generator so that the other draws stay as they were).
  double ripple_rad = 0;
  double ripple_harmonic = 1;
};

// Driving at a real robot's speed (the OptiOdom runs': 0.1 m/s, 0.2 rad/s), slip-free.
inline SimOptions slowDrive(unsigned seed, double duration_s = 600) {
  SimOptions o;
  o.seed = seed;
  o.duration_s = duration_s;
  o.speed_m_s = 0.1;
  o.yaw_rate_rad_s = 0.2;
  return o;
}

// Roller ripple of 4 mrad with 10 rollers per wheel (docs/slip-real.md's stand-in for a real
// robot's residual).
inline SimOptions withRipple(SimOptions o) {
  o.ripple_rad = 0.004;
  o.ripple_harmonic = 10;
  return o;
}

struct SimLog {
  data::EncoderLog log;
  data::Trajectory truth;            // T_world_body(0) = identity, encoder clock
  std::vector<double> radius_m;      // actual wheel radii
};

// The 4-wheel platform of the tests: paper layout r = 0.05 m, L = 0.25 m, 1024 counts per
// motor revolution, gear 10 (q = 0.61 mrad), 16-bit counters.
inline data::Platform simPlatform() {
  data::Platform p;
  p.wheel_radius_m = 0.05;
  p.half_base_m = 0.25;
  p.gear_ratio = 10;
  p.encoder_counts_per_rev = 1024;
  p.encoder_bits = 16;
  return p;
}

inline SimLog simulate(const data::Platform& nominal, const SimOptions& o) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  // Twist: two sinusoids per component, periods 4..30 s.
  double amp[3][2], w[3][2], ph[3][2];
  for (int c = 0; c < 3; ++c)
    for (int h = 0; h < 2; ++h) {
      amp[c][h] = (c < 2 ? o.speed_m_s : o.yaw_rate_rad_s) * (0.4 + 0.6 * U(rng));
      w[c][h] = 2 * M_PI / (4.0 + 26.0 * U(rng));
      ph[c][h] = 2 * M_PI * U(rng);
    }
  auto twist = [&](double t) {
    Eigen::Vector3d v;
    for (int c = 0; c < 3; ++c) v(c) = amp[c][0] * std::sin(w[c][0] * t + ph[c][0]) + amp[c][1] * std::sin(w[c][1] * t + ph[c][1]);
    return v;
  };
  std::vector<data::WheelGeometry> actual = nominal.layout();
  SimLog out;
  for (auto& g : actual) {
    g.radius_m *= 1.0 + o.radius_sigma * N(rng);
    out.radius_m.push_back(g.radius_m);
  }
  const Eigen::MatrixX3d J = data::wheelJacobian(actual);
  const int n = static_cast<int>(actual.size());
  const double q = nominal.radPerCount();
  std::vector<double> phase(n), start(n), theta(n, 0.0);
  for (int i = 0; i < n; ++i) {
    phase[i] = U(rng);
    start[i] = std::floor(U(rng) * 65536.0);
  }
  std::vector<double> psi(n);
  std::mt19937 rng_psi(o.seed + 7919);
  for (int i = 0; i < n; ++i) psi[i] = 2 * M_PI * U(rng_psi);
  const auto samples = static_cast<size_t>(std::llround(o.duration_s * o.rate_hz));
  const double dt = 1.0 / o.rate_hz, h = dt / o.substeps;
  out.log.wheel_count = n;
  mrpt::math::TPose2D pose(0, 0, 0);
  auto record = [&](double t) {
    out.log.t_encoder_s.push_back(t);
    for (int i = 0; i < n; ++i) {
      const double read =
          o.ripple_rad == 0 ? theta[i] : theta[i] - o.ripple_rad * std::sin(o.ripple_harmonic * theta[i] + psi[i]);
      auto c = static_cast<int64_t>(std::floor(read / q + phase[i]) + start[i]);
      if (nominal.encoder_bits > 0) {
        const int64_t m = int64_t{1} << nominal.encoder_bits;
        c = ((c % m) + m) % m;
      }
      out.log.ticks.push_back(c);
    }
    out.truth.push_back(t, pose);
  };
  record(0.0);
  for (size_t k = 1; k <= samples; ++k) {
    for (int s = 0; s < o.substeps; ++s) {
      const double tm = (static_cast<double>(k - 1) + (s + 0.5) / o.substeps) * dt;
      const Eigen::Vector3d v = twist(tm);
      pose = odometry::composeArc(pose, v * h);
      const Eigen::VectorXd rates = J * v;
      for (int i = 0; i < n; ++i) {
        double r = rates(i);
        for (const SlipEvent& e : o.slips)
          if (e.wheel == i && tm >= e.t_start_s && tm < e.t_end_s) r = e.rate_scale * r + e.extra_rate_rad_s;
        theta[i] += r * h;
      }
    }
    record(static_cast<double>(k) * dt);
  }
  return out;
}

// Spin, skid, reverse spin, strong skid: one per wheel, on a 60 s log.
inline std::vector<SlipEvent> fourSlips() {
  return {{8.0, 9.5, 0, 1.0, 4.0}, {20.0, 21.0, 1, 0.4, 0.0}, {33.0, 35.0, 2, 1.0, -3.0}, {47.0, 47.8, 3, 0.2, 0.0}};
}

// The attribution benchmark (tests/odometry/test_slip_attribution.cpp, docs/slip-real.md).
// Four events per 60 s log, 12 s apart: spin (extra rate 1-4 rad/s, either sign), skid (rate
// scale 0-0.6) or creep (0.85-0.95), 0.3-1.5 s long, on a random wheel.
inline std::vector<SlipEvent> drawEvents(std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<SlipEvent> ev;
  for (int e = 0; e < 4; ++e) {
    SlipEvent s;
    s.t_start_s = 6.0 + 12.0 * e + 2.0 * U(rng);
    s.t_end_s = s.t_start_s + 0.3 + 1.2 * U(rng);
    s.wheel = static_cast<int>(4 * U(rng)) % 4;
    const double kind = U(rng);
    if (kind < 1.0 / 3) {
      s.extra_rate_rad_s = (U(rng) < 0.5 ? -1 : 1) * (1.0 + 3.0 * U(rng));
    } else if (kind < 2.0 / 3) {
      s.rate_scale = 0.6 * U(rng);
    } else {
      s.rate_scale = 0.85 + 0.1 * U(rng);
    }
    ev.push_back(s);
  }
  return ev;
}

// Seed s of the benchmark: a 60 s log at rate_hz (100 Hz, the rate tau was fitted at), radii
// 1.5 % off (radius_sigma), speeds drawn, four events. Everything but the radii is the same
// whatever radius_sigma.
inline SimLog benchmarkLog(const data::Platform& p, unsigned seed, std::vector<SlipEvent>& events,
                          double radius_sigma = 0.015, double rate_hz = 100) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  SimOptions o;
  o.seed = seed;
  o.radius_sigma = radius_sigma;
  o.speed_m_s = 0.1 + 0.4 * U(rng);
  o.yaw_rate_rad_s = 0.1 + 0.5 * U(rng);
  o.slips = events = drawEvents(rng);
  o.rate_hz = rate_hz;
  o.substeps = std::max(1, static_cast<int>(std::lround(1000 / rate_hz)));  // 1 kHz integration
  return simulate(p, o);
}

// The detected interval that overlaps event e most, or nullptr.
inline const odometry::SlipInterval* matchingInterval(const std::vector<odometry::SlipInterval>& slips,
                                                      const SlipEvent& e) {
  const odometry::SlipInterval* best = nullptr;
  double overlap = 0;
  for (const odometry::SlipInterval& iv : slips) {
    const double ov = std::min(iv.t_end_s, e.t_end_s) - std::max(iv.t_start_s, e.t_start_s);
    if (ov > overlap) overlap = ov, best = &iv;
  }
  return best;
}

// Seed s of the benchmark (at rate_hz) and robustOdometry of `o` on it, without the covariance
// pass.
struct BenchmarkRun {
  std::vector<SlipEvent> truth;
  SimLog sim;
  odometry::OdometryResult result;
};
inline BenchmarkRun benchmarkRun(const data::Platform& p, unsigned seed, odometry::OdometryOptions o = {},
                                 double rate_hz = 100) {
  BenchmarkRun b;
  b.sim = benchmarkLog(p, seed, b.truth, 0.015, rate_hz);
  o.covariance = false;
  b.result = odometry::robustOdometry(p, b.sim.log, o);
  return b;
}

// The detected interval (default options) matching each event of benchmark seeds [from, to),
// with its true wheel.
inline std::vector<std::pair<odometry::SlipInterval, int>> benchmarkEvents(const data::Platform& p, unsigned from,
                                                                           unsigned to) {
  std::vector<std::pair<odometry::SlipInterval, int>> events;
  for (unsigned seed = from; seed < to; ++seed) {
    const BenchmarkRun b = benchmarkRun(p, seed);
    for (const SlipEvent& e : b.truth)
      if (const odometry::SlipInterval* iv = matchingInterval(b.result.slips, e)) events.emplace_back(*iv, e.wheel);
  }
  return events;
}

// Ratios of robust to plain least squares' max position error over logs: mean, worst, logs worse
// (by more than `tolerance`: rounding).
struct Score {
  double sum = 0, worst = 0, tolerance = 0;
  size_t worse = 0, logs = 0;
  double mean() const { return sum / static_cast<double>(logs); }
  void add(double ratio) { sum += ratio, worse += ratio > 1 + tolerance, ++logs, worst = std::max(worst, ratio); }
};

// Max position error of est against truth, pose by pose (same stamps).
inline double maxPositionError(const data::Trajectory& truth, const data::Trajectory& est) {
  double m = 0;
  for (size_t k = 0; k < truth.size(); ++k)
    m = std::max(m, std::hypot(truth.T_world_body[k].x - est.T_world_body[k].x,
                               truth.T_world_body[k].y - est.T_world_body[k].y));
  return m;
}

// Plain least squares' max position error on a simulated log (slip test off).
inline double plainMaxError(const data::Platform& p, const SimLog& sim) {
  odometry::OdometryOptions plain;
  plain.covariance = false;
  plain.slip.enabled = false;
  return maxPositionError(sim.truth, odometry::robustOdometry(p, sim.log, plain).trajectory);
}

// One attribution: its confidence and whether the named wheel was the true one.
struct Outcome {
  double confidence = 0;
  bool right = false;
};

// Reliability of `confidence`: bins against the fraction named right (printed when asked), the
// expected calibration error, the names right and the wrong ones above 0.9.
struct Reliability {
  double ece = 0;
  size_t right = 0, sure_wrong = 0;
};
inline Reliability reliability(const std::vector<Outcome>& out, bool print) {
  const double edges[] = {0.25, 0.4, 0.6, 0.8, 0.9, 1.0001};
  Reliability r;
  if (print) std::printf("confidence bin   n  mean conf  fraction right\n");
  for (int b = 0; b < 5; ++b) {
    double c = 0;
    size_t n = 0, k = 0;
    for (const Outcome& x : out)
      if (x.confidence >= edges[b] && x.confidence < edges[b + 1]) c += x.confidence, ++n, k += x.right;
    if (n == 0) continue;
    if (print)
      std::printf("[%.2f, %.2f)  %3zu  %9.3f  %14.3f\n", edges[b], std::min(edges[b + 1], 1.0), n, c / n,
                  static_cast<double>(k) / n);
    r.ece += std::abs(c / n - static_cast<double>(k) / n) * static_cast<double>(n) / static_cast<double>(out.size());
  }
  for (const Outcome& x : out) r.right += x.right, r.sure_wrong += !x.right && x.confidence > 0.9;
  return r;
}

}  // namespace omniloc::test
