// Wheel odometry throughput [samples/s] on one core, 4 wheels, 16-bit counters, 1e6 samples
// (2.8 h at 100 Hz, seeded generator of tests/support/slip_sim.h, slip-free):
// - RobustOdometry: omniloc's pipeline (decoding with glitch rules, chi-square slip test,
//   wheel identification, re-fit, exact-arc integration), with and without covariance, and
//   on a log with a 1-s wheel spin every 20 s;
// - FusedOdometry: the same result from fusedOdometry (decoding, then one streaming pass of
//   slip test and integration); *ReplayOptions: with the options `omniloc replay` sets
//   (covariance on, glitches and slips reported only, a wheel-naming hook);
// - CPose2DComposition: decoding + fixed J^+ + composing mrpt::poses::CPose2D increments;
// - EigenSvdPerSample: decoding + JacobiSVD pseudo-inverse solve per sample + exact arc
//   (on the first 1e5 samples: it is slow);
// - Stage*: decoding, slip test and arc integration of RobustOdometry alone.
// Output storage is allocated once and reused by every contender. Compare items_per_second
// of the same run.

#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/odometry.h>

#include <Eigen/SVD>
#include <benchmark/benchmark.h>
#include <mrpt/poses/CPose2D.h>

#include "support/slip_sim.h"

namespace {

using namespace omniloc;

const test::SimLog& benchLog() {
  static const test::SimLog log = [] {
    test::SimOptions o;
    o.duration_s = 1e4;
    o.substeps = 1;
    o.seed = 3;
    return test::simulate(test::simPlatform(), o);
  }();
  return log;
}

// The same with a 1-s spin on a wheel every 20 s (500 slip intervals).
const test::SimLog& slippingLog() {
  static const test::SimLog log = [] {
    test::SimOptions o;
    o.duration_s = 1e4;
    o.substeps = 1;
    o.seed = 3;
    for (int e = 0; e < 500; ++e) o.slips.push_back({10.0 + 20.0 * e, 11.0 + 20.0 * e, e % 4, 1.0, 4.0});
    return test::simulate(test::simPlatform(), o);
  }();
  return log;
}

void robust(benchmark::State& state, bool covariance, bool slipping = false, bool fused = false,
            bool replay_options = false) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = slipping ? slippingLog().log : benchLog().log;
  odometry::OdometryOptions o;
  o.covariance = covariance;
  std::vector<odometry::SlipInterval> history;
  if (replay_options) {  // as runReplay sets them without --robust (no video: the hook keeps the history)
    o.decode.report_only = true;
    o.exclude_slipping_wheel = false;
    o.identify_slip_wheels = [&history](const odometry::DecodedEncoders&, std::vector<odometry::SlipInterval>& s) {
      history = s;
    };
  }
  odometry::OdometryResult r;  // storage reused across iterations, as the peers reuse theirs
  const auto run = fused ? &odometry::fusedOdometry
                         : static_cast<void (*)(const data::Platform&, const data::EncoderLog&,
                                                const odometry::OdometryOptions&, odometry::OdometryResult&)>(
                               &odometry::robustOdometry);
  run(p, log, o, r);  // untimed: allocates that storage
  for (auto _ : state) {
    run(p, log, o, r);
    benchmark::DoNotOptimize(r.trajectory.T_world_body.back().x);
  }
  state.counters["slip_intervals"] = static_cast<double>(r.slips.size());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(log.size()));
}
void BM_RobustOdometry(benchmark::State& state) { robust(state, false); }
void BM_RobustOdometryWithCovariance(benchmark::State& state) { robust(state, true); }
void BM_RobustOdometrySlipping(benchmark::State& state) { robust(state, false, true); }
void BM_FusedOdometry(benchmark::State& state) { robust(state, false, false, true); }
void BM_FusedOdometryWithCovariance(benchmark::State& state) { robust(state, true, false, true); }
void BM_FusedOdometrySlipping(benchmark::State& state) { robust(state, false, true, true); }
void BM_FusedOdometryReplayOptions(benchmark::State& state) { robust(state, true, false, true, true); }

// The stages of RobustOdometry alone.
void BM_StageDecode(benchmark::State& state) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = benchLog().log;
  odometry::DecodedEncoders dec;
  odometry::decodeEncoders(log, p, {}, dec);  // untimed: allocates
  for (auto _ : state) {
    odometry::decodeEncoders(log, p, {}, dec);
    benchmark::DoNotOptimize(dec.dtheta.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(log.size()));
}
void BM_StageSlipTest(benchmark::State& state) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = benchLog().log;
  const odometry::DecodedEncoders dec = odometry::decodeEncoders(log, p);
  for (auto _ : state) benchmark::DoNotOptimize(odometry::detectSlip(dec, p).size());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(log.size()));
}

void BM_StageArcIntegration(benchmark::State& state) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = benchLog().log;
  const odometry::DecodedEncoders dec = odometry::decodeEncoders(log, p);
  const odometry::LeastSquaresKinematics kin(p.layout());
  const Eigen::Matrix3Xd xi = kin.J_twist_wheels() * dec.dtheta;
  std::vector<mrpt::math::TPose2D> out(log.size());
  for (auto _ : state) {
    odometry::ArcIntegrator arc({0, 0, 0});
    for (Eigen::Index k = 0; k < xi.cols(); ++k) {
      arc.step(xi(0, k), xi(1, k), xi(2, k));
      out[static_cast<size_t>(k)] = arc.pose();
    }
    benchmark::DoNotOptimize(out.back().x);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(log.size()));
}

void BM_CPose2DComposition(benchmark::State& state) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = benchLog().log;
  const Eigen::Matrix<double, 3, 4> Jp = odometry::LeastSquaresKinematics(p.layout()).J_twist_wheels();
  const double q = p.radPerCount();
  std::vector<mrpt::math::TPose2D> out(log.size());
  for (auto _ : state) {
    mrpt::poses::CPose2D pose(0, 0, 0);
    out[0] = pose.asTPose();
    for (size_t k = 1; k < log.size(); ++k) {
      Eigen::Vector4d d;
      for (int i = 0; i < 4; ++i) d(i) = q * static_cast<double>(odometry::countDelta(log.at(k - 1, i), log.at(k, i), 16));
      const Eigen::Vector3d xi = Jp * d;
      pose = pose + mrpt::poses::CPose2D(xi.x(), xi.y(), xi.z());
      out[k] = pose.asTPose();
    }
    benchmark::DoNotOptimize(out.back().x);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(log.size()));
}

void BM_EigenSvdPerSample(benchmark::State& state) {
  const data::Platform p = test::simPlatform();
  const data::EncoderLog& log = benchLog().log;
  const Eigen::Matrix<double, 4, 3> J = data::wheelJacobian(p.layout());
  const double q = p.radPerCount();
  const size_t n = std::min<size_t>(log.size(), 100000);  // slow: a tenth of the log
  std::vector<mrpt::math::TPose2D> out(n);
  for (auto _ : state) {
    mrpt::math::TPose2D pose(0, 0, 0);
    out[0] = pose;
    for (size_t k = 1; k < n; ++k) {
      Eigen::Vector4d d;
      for (int i = 0; i < 4; ++i) d(i) = q * static_cast<double>(odometry::countDelta(log.at(k - 1, i), log.at(k, i), 16));
      const Eigen::JacobiSVD<Eigen::Matrix<double, 4, 3>> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::Vector3d xi = svd.solve(d);
      pose = odometry::composeArc(pose, xi);
      out[k] = pose;
    }
    benchmark::DoNotOptimize(out.back().x);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(n));
}

BENCHMARK(BM_RobustOdometry)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RobustOdometryWithCovariance)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RobustOdometrySlipping)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusedOdometry)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusedOdometryWithCovariance)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusedOdometrySlipping)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusedOdometryReplayOptions)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StageDecode)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StageSlipTest)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StageArcIntegration)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CPose2DComposition)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EigenSvdPerSample)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
