// Whole `omniloc replay` (tracking, calibration, odometry, fusion, metrics, report) against
// decoding the same video alone, on the simulator's 48 s `calibration` recording (made once in
// a temporary folder). Real time: wall clock (the replay overlaps decoding and tracking).
// Report: the ratio replay / decode and the real-time factor of each.
#include <omniloc/replay/replay.h>
#include <omniloc/sim/simulator.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>

#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>
#include <opencv2/videoio.hpp>

namespace {

namespace fs = std::filesystem;

const fs::path& dataset() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("omniloc-bench-replay-" + std::to_string(std::random_device{}()));
    const omniloc::sim::ScenarioConfig c = omniloc::sim::makeScenario("calibration", 1);
    const omniloc::sim::SimResult r = omniloc::sim::simulate(c);
    omniloc::sim::writeDataset(c, r, d);
    omniloc::sim::writeVideo(c, r, d, false);
    return d;
  }();
  return dir;
}

constexpr double kRecordingS = 48.0;

// Wall time summed over iterations.
struct Wall {
  double s = 0;
  size_t n = 0;
  struct Scope {
    explicit Scope(Wall& w) : w_(w), t0_(std::chrono::steady_clock::now()) {}
    ~Scope() { w_.s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(), ++w_.n; }
    Wall& w_;
    std::chrono::steady_clock::time_point t0_;
  };
};

double g_decode_s = 0;  // mean wall time of BM_DecodeVideoOnly (runs first)

void report(benchmark::State& state, const Wall& w) {
  const double mean = w.s / static_cast<double>(std::max<size_t>(w.n, 1));
  state.counters["wall_s"] = mean;
  state.counters["realtime_factor"] = kRecordingS / mean;
  if (g_decode_s == 0) g_decode_s = mean;
  else state.counters["ratio_to_decode"] = mean / g_decode_s;
}

void BM_DecodeVideoOnly(benchmark::State& state) {
  const fs::path video = dataset() / "video.mkv";
  Wall wall;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    cv::VideoCapture cap(video.string(), cv::CAP_FFMPEG);
    cv::Mat frame;
    size_t n = 0;
    while (cap.read(frame)) ++n;
    benchmark::DoNotOptimize(n);
  }
  report(state, wall);
}
BENCHMARK(BM_DecodeVideoOnly)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

void BM_ReplayWhole(benchmark::State& state) {
  omniloc::replay::ReplayOptions o;
  o.dataset = dataset();
  o.out = dataset() / "out";
  o.robust = true;
  Wall wall;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    const omniloc::replay::ReplayResult r = omniloc::replay::runReplay(o);
    benchmark::DoNotOptimize(r.odometry.trajectory.size());
  }
  report(state, wall);
}
BENCHMARK(BM_ReplayWhole)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  dataset();
  spdlog::set_level(spdlog::level::warn);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(dataset(), ec);
  return 0;
}
