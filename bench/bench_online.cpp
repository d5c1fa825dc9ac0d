// Online estimator (fusion/online_estimator.h): cost per encoder sample and per late camera
// frame (50-100 ms delay, so 5-10 buffered samples re-applied), against a plain EKF that
// applies each frame on arrival without a delay buffer (predict + cameraUpdate only).
#include <fusion/fused_sim.h>

#include <omniloc/fusion/online_estimator.h>

#include <benchmark/benchmark.h>

namespace {

const omniloc::test::FusedSim& sim() {
  static const omniloc::test::FusedSim f = omniloc::test::makeFusedSim({.seed = 1, .duration_s = 30.0, .outlier_every = 0});
  return f;
}

// Whole recording (30 s: 3000 samples at 100 Hz, 839 frames at 30 Hz arriving 75 ms late)
// through the filter; items = encoder samples. Per frame: (WithFrames - OdometryOnly) / frames.
void runOnline(benchmark::State& state, bool cameras) {
  const auto& f = sim();
  const auto& t = f.odo.trajectory.t_s;
  for (auto _ : state) {
    omniloc::fusion::OnlineEstimator est;
    size_t next = 0;
    est.initialize(t[0], Eigen::Vector3d::Zero(), 1e-4 * Eigen::Matrix3d::Identity());  // predicts from the start
    for (size_t k = 1; k < t.size(); ++k) {
      est.addOdometry(t[k], f.increments[k - 1].xi_body, f.increments[k - 1].covariance);
      while (cameras && next < f.camera.size() && f.camera.t_s[next] + 0.075 <= t[k]) {
        const auto& p = f.camera.T_world_body[next++];
        est.addCamera(f.camera.t_s[next - 1], {p.x, p.y, p.phi}, f.R);
      }
    }
    benchmark::DoNotOptimize(est.estimate());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * (t.size() - 1)));
  state.counters["frames"] = static_cast<double>(f.camera.size());
}

void runPlain(benchmark::State& state, bool cameras) {
  const auto& f = sim();
  const auto& t = f.odo.trajectory.t_s;
  const double gate = omniloc::fusion::chiSquareQuantile(3, 0.999);
  for (auto _ : state) {
    omniloc::fusion::PoseBelief b{t[0], Eigen::Vector3d::Zero(), 1e-4 * Eigen::Matrix3d::Identity()};
    size_t next = 0;
    for (size_t k = 1; k < t.size(); ++k) {
      omniloc::fusion::predict(b, f.increments[k - 1].xi_body, f.increments[k - 1].covariance, t[k]);
      while (cameras && next < f.camera.size() && f.camera.t_s[next] + 0.075 <= t[k]) {
        const auto& p = f.camera.T_world_body[next++];
        omniloc::fusion::cameraUpdate(b, {p.x, p.y, p.phi}, f.R, gate);  // applied now, not at capture
      }
    }
    benchmark::DoNotOptimize(b);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * (t.size() - 1)));
  state.counters["frames"] = static_cast<double>(f.camera.size());
}

void BM_OnlineOdometryOnly(benchmark::State& s) { runOnline(s, false); }
void BM_OnlineWithLateFrames(benchmark::State& s) { runOnline(s, true); }
void BM_PlainEkfOdometryOnly(benchmark::State& s) { runPlain(s, false); }
void BM_PlainEkfWithFrames(benchmark::State& s) { runPlain(s, true); }
BENCHMARK(BM_OnlineOdometryOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OnlineWithLateFrames)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlainEkfOdometryOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlainEkfWithFrames)->Unit(benchmark::kMillisecond);

}  // namespace
