// Whole `omniloc replay --calibrate` (tracking, calibration, odometry, fusion, metrics, report)
// against decoding the same video alone on one thread (cv::VideoCapture::read in a loop: what a
// replay bound by one decoder costs at least), on the simulator's 48 s `calibration` recording
// (made once in a temporary folder) as FFV1 (what `omniloc sim` writes) and transcoded to MJPG
// (what USB cameras deliver). Replay with one decoder (--decoders 1) and with one per core
// (--decoders 0, vision/video_reader.h); MJPG tracked on its JPEG luma (the default) and with
// --mjpg-colour. Wall clock; counters: wall_s, realtime_factor and ratio_to_decode (the replay
// over the one-thread FFmpeg decode of the same file, measured in the same run); for MJPG also
// ratio_to_luma_decode, over decoding the JPEG luma alone on one thread (cv::imdecode
// IMREAD_GRAYSCALE on the packets: the cheapest decoding of what the default replay tracks).
// Issue 18's bounds: FFV1 <= 0.75, MJPG <= 0.8 with one decoder per core on 2 cores.
#include <omniloc/replay/replay.h>
#include <omniloc/sim/simulator.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace {

namespace fs = std::filesystem;

const fs::path& dataset() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("omniloc-bench-replay-" + std::to_string(std::random_device{}()));
    const omniloc::sim::ScenarioConfig c = omniloc::sim::makeScenario("calibration", 1);
    const omniloc::sim::SimResult r = omniloc::sim::simulate(c);
    omniloc::sim::writeDataset(c, r, d / "ffv1");
    omniloc::sim::writeVideo(c, r, d / "ffv1", false);
    // The same recording with its video transcoded to MJPG (OpenCV's default quality, 95).
    fs::create_directories(d / "mjpg");
    for (const fs::directory_entry& e : fs::directory_iterator(d / "ffv1"))
      if (e.path().stem() != "video") fs::copy(e.path(), d / "mjpg" / e.path().filename());
    cv::VideoCapture in((d / "ffv1" / "video.mkv").string(), cv::CAP_FFMPEG);
    cv::VideoWriter out((d / "mjpg" / "video.avi").string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                        c.camera.fps, cv::Size(static_cast<int>(in.get(cv::CAP_PROP_FRAME_WIDTH)),
                                               static_cast<int>(in.get(cv::CAP_PROP_FRAME_HEIGHT))));
    for (cv::Mat f; in.read(f);) out.write(f);
    return d;
  }();
  return dir;
}

const char* const kCodec[] = {"ffv1", "mjpg"};
const char* const kVideo[] = {"video.mkv", "video.avi"};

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

double g_decode_s[2] = {0, 0};  // mean wall time of BM_DecodeOneThread per codec (runs first)
double g_luma_decode_s = 0;      // BM_DecodeMjpgLumaOneThread

void report(benchmark::State& state, const Wall& w, int codec, bool decode) {
  const double mean = w.s / static_cast<double>(std::max<size_t>(w.n, 1));
  state.counters["wall_s"] = mean;
  state.counters["realtime_factor"] = kRecordingS / mean;
  if (decode) g_decode_s[codec] = mean;
  else if (g_decode_s[codec] > 0) state.counters["ratio_to_decode"] = mean / g_decode_s[codec];
  if (!decode && codec == 1 && g_luma_decode_s > 0) state.counters["ratio_to_luma_decode"] = mean / g_luma_decode_s;
}

void BM_DecodeOneThread(benchmark::State& state) {
  const int codec = static_cast<int>(state.range(0));
  state.SetLabel(kCodec[codec]);
  const fs::path video = dataset() / kCodec[codec] / kVideo[codec];
  Wall wall;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    cv::VideoCapture cap(video.string(), cv::CAP_FFMPEG);
    cv::Mat frame;
    size_t n = 0;
    while (cap.read(frame)) ++n;
    benchmark::DoNotOptimize(n);
  }
  report(state, wall, codec, true);
}
BENCHMARK(BM_DecodeOneThread)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

void BM_DecodeMjpgLumaOneThread(benchmark::State& state) {
  const fs::path video = dataset() / kCodec[1] / kVideo[1];
  Wall wall;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    cv::VideoCapture cap(video.string(), cv::CAP_FFMPEG);
    if (!cap.set(cv::CAP_PROP_FORMAT, -1)) state.SkipWithError("no raw stream");
    size_t n = 0;
    for (cv::Mat packet; cap.read(packet); ++n) benchmark::DoNotOptimize(cv::imdecode(packet, cv::IMREAD_GRAYSCALE).data);
    benchmark::DoNotOptimize(n);
  }
  g_luma_decode_s = wall.s / static_cast<double>(std::max<size_t>(wall.n, 1));
  state.counters["wall_s"] = g_luma_decode_s;
}
BENCHMARK(BM_DecodeMjpgLumaOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// range(0): codec; range(1): decoders (1, or 0 = one per core); range(2): 1 = --mjpg-colour.
void BM_ReplayCalibrate(benchmark::State& state) {
  const int codec = static_cast<int>(state.range(0));
  omniloc::replay::ReplayOptions o;
  o.dataset = dataset() / kCodec[codec];
  o.out = o.dataset / "out";
  o.robust = true;
  o.calibrate = omniloc::replay::CalibrateMode::kAlways;
  o.decoders = static_cast<int>(state.range(1));
  o.mjpg_luma = state.range(2) == 0;
  Wall wall;
  std::string decoding;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    const omniloc::replay::ReplayResult r = omniloc::replay::runReplay(o);
    decoding = r.decoding;
    benchmark::DoNotOptimize(r.odometry.trajectory.size());
  }
  state.SetLabel(std::string(kCodec[codec]) + ": " + decoding);
  report(state, wall, codec, false);
}
BENCHMARK(BM_ReplayCalibrate)
    ->Args({0, 1, 0})
    ->Args({0, 0, 0})
    ->Args({1, 1, 0})
    ->Args({1, 0, 0})
    ->Args({1, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

// `omniloc batch` over eight simulated 8 s square recordings with video (made once): -j 1, then
// -j 2; ratio_to_singles = the -j 2 wall time over the sum of the single replays' wall times
// (status.json of the -j 1 run). Issue 18's bound: 0.6 on 2 cores.
const fs::path& batchRecordings() {
  static const fs::path dir = [] {
    const fs::path d = dataset() / "batch";
    for (int i = 1; i <= 8; ++i) {
      omniloc::sim::ScenarioConfig c = omniloc::sim::makeScenario("square", static_cast<uint64_t>(i));
      c.duration_s = 8.0;
      const omniloc::sim::SimResult r = omniloc::sim::simulate(c);
      const fs::path rec = d / "recs" / ("rec-" + std::to_string(i));
      omniloc::sim::writeDataset(c, r, rec);
      omniloc::sim::writeVideo(c, r, rec, false);
    }
    return d;
  }();
  return dir;
}

double g_batch_singles_s = 0;

void BM_Batch8(benchmark::State& state) {
  const int j = static_cast<int>(state.range(0));
  const fs::path d = batchRecordings(), out = d / ("out-j" + std::to_string(j));
  Wall wall;
  for (auto _ : state) {
    const Wall::Scope scope(wall);
    const std::string cmd = std::string(OMNILOC_BINARY) + " batch " + (d / "recs").string() + " --out " + out.string() +
                            " -j " + std::to_string(j) + " --replay-flags=--robust > /dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) state.SkipWithError("omniloc batch failed");
  }
  const double mean = wall.s / static_cast<double>(std::max<size_t>(wall.n, 1));
  state.counters["wall_s"] = mean;
  if (j == 1) {
    g_batch_singles_s = 0;
    for (const fs::directory_entry& e : fs::directory_iterator(out))
      if (fs::exists(e.path() / "status.json"))
        g_batch_singles_s += nlohmann::json::parse(std::ifstream(e.path() / "status.json"))["wall_s"].get<double>();
    state.counters["sum_of_singles_s"] = g_batch_singles_s;
  } else if (g_batch_singles_s > 0) {
    state.counters["ratio_to_singles"] = mean / g_batch_singles_s;
  }
}
BENCHMARK(BM_Batch8)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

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
