// Calibration cost on a 10-minute recording (1 kHz encoders, 30 Hz camera-like reference on
// its own clock), next to the cost of loading the same recording from its files.
// Issue target: calibration under 5 s on 2 cores.

#include <omniloc/data/encoders.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/fusion/calibration.h>

#include <filesystem>
#include <random>

#include <benchmark/benchmark.h>

#include "support/slip_sim.h"

namespace {

struct TenMinutes {
  omniloc::test::SimLog sim;
  omniloc::data::Trajectory camera;
  std::filesystem::path dir;
  TenMinutes() {
    omniloc::data::Platform truth = omniloc::test::simPlatform();
    truth.half_base_m = 0.2513;
    omniloc::test::SimOptions o;
    o.duration_s = 600;
    o.rate_hz = 1000;
    o.substeps = 1;
    o.radius_sigma = 0.004;
    sim = omniloc::test::simulate(truth, o);
    std::mt19937 rng(4);
    std::normal_distribution<double> N(0.0, 1.0);
    for (double t = 0.05; t + 0.0237 < o.duration_s - 0.05; t += 1.0 / 30) {
      mrpt::math::TPose2D p;
      omniloc::data::interpolate(sim.truth, t + 0.0237, p);
      p.x += 1e-4 * N(rng);
      p.y += 1e-4 * N(rng);
      camera.push_back(t, p);
    }
    dir = std::filesystem::temp_directory_path() / "omniloc-bench-fusion";
    std::filesystem::create_directories(dir);
    omniloc::data::writeEncoders(sim.log, dir / "encoders.csv");
    omniloc::data::writeTum(camera, dir / "camera.tum");
  }
  ~TenMinutes() { std::filesystem::remove_all(dir); }
};

TenMinutes& recording() {
  static TenMinutes r;
  return r;
}

void BM_LoadRecording(benchmark::State& state) {
  const auto& r = recording();
  for (auto _ : state) {
    auto log = omniloc::data::readEncoders(r.dir / "encoders.csv");
    auto cam = omniloc::data::readTum(r.dir / "camera.tum");
    benchmark::DoNotOptimize(log.ticks.data());
    benchmark::DoNotOptimize(cam.t_s.data());
  }
}
BENCHMARK(BM_LoadRecording)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Calibrate10Minutes(benchmark::State& state) {
  const auto& r = recording();
  omniloc::fusion::CalibrationRecording rec;
  rec.name = "bench";
  rec.encoders = &r.sim.log;
  rec.reference = r.camera;
  rec.estimate_time_offset = true;
  for (auto _ : state) {
    auto res = omniloc::fusion::calibrate(omniloc::test::simPlatform(), {rec}, {});
    benchmark::DoNotOptimize(res.calibration.half_base_m);
    state.counters["segments"] = res.segments;
    state.counters["iterations"] = res.iterations;
  }
}
BENCHMARK(BM_Calibrate10Minutes)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
