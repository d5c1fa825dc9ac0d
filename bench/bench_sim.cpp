// omniloc sim throughput: a 48 s scenario with video (target: under 30 s on 2 cores) against
// its peers in the same run: the same scenario without video (physics + dataset files) and
// the physics alone.
#include <omniloc/sim/simulator.h>

#include <filesystem>
#include <random>

#include <benchmark/benchmark.h>

namespace {

omniloc::sim::ScenarioConfig scenario() {
  omniloc::sim::ScenarioConfig c = omniloc::sim::makeScenario("random", 1);
  c.duration_s = 48.0;
  return c;
}

std::filesystem::path outDir() {
  return std::filesystem::temp_directory_path() / ("omniloc-bench-sim-" + std::to_string(std::random_device{}()));
}

void BM_Sim48sPhysics(benchmark::State& state) {
  const auto c = scenario();
  for (auto _ : state) benchmark::DoNotOptimize(omniloc::sim::simulate(c));
}
BENCHMARK(BM_Sim48sPhysics)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_Sim48sNoVideo(benchmark::State& state) {
  const auto c = scenario();
  const auto dir = outDir();
  for (auto _ : state) omniloc::sim::writeDataset(c, omniloc::sim::simulate(c), dir);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_Sim48sNoVideo)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_Sim48sWithVideo(benchmark::State& state) {
  const auto c = scenario();
  const auto dir = outDir();
  size_t frames = 0;
  for (auto _ : state) {
    const auto r = omniloc::sim::simulate(c);
    omniloc::sim::writeDataset(c, r, dir);
    frames = omniloc::sim::writeVideo(c, r, dir, false);
  }
  state.counters["frames"] = static_cast<double>(frames);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_Sim48sWithVideo)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
