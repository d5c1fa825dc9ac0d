// omniloc live: latency from frame arrival to pose out (live::LiveTracker: the encoder samples
// that arrived with the frame, LED tracker, online EKF update) on 640x480 simulated frames of
// the square scenario, against two named peers measured in the same run:
// - FFV1 decode of the same frames (cv::VideoCapture::read: what a recorded camera costs to
//   deliver, and `omniloc track`'s decode cost per frame);
// - LedTracker::track alone (`omniloc track`'s tracking cost per frame).
// items = frames; per-frame time = 1 / items_per_second.
#include <omniloc/live/live.h>
#include <omniloc/live/sources.h>

#include <filesystem>
#include <unistd.h>

#include <benchmark/benchmark.h>
#include <opencv2/videoio.hpp>

namespace {

struct Sequence {
  std::shared_ptr<omniloc::live::SimRun> sim;
  std::vector<cv::Mat> frames;
  std::vector<double> t_camera_s;
  std::vector<std::vector<omniloc::live::EncoderSample>> samples;  // arrived with frame k
  std::filesystem::path video;
};

// 150 frames (5 s, the platform moving) of the square scenario, their encoder samples, and the
// same frames as an FFV1 file.
const Sequence& sequence() {
  static const Sequence s = [] {
    Sequence q;
    q.sim = omniloc::live::makeSimRun("square", 1, 0);
    const auto& r = q.sim->result;
    const double offset = q.sim->config.camera.time_offset_s;
    size_t next = 0;
    q.video = std::filesystem::temp_directory_path() / ("bench-live-" + std::to_string(::getpid()) + ".mkv");
    cv::VideoWriter w(q.video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 30,
                      cv::Size(q.sim->camera.image_width, q.sim->camera.image_height), false);
    for (size_t k = 30; k < 180 && k < r.frames.size(); ++k) {
      q.frames.push_back(omniloc::sim::renderSimFrame(q.sim->config, r, q.sim->camera, k));
      w.write(q.frames.back());
      q.t_camera_s.push_back(r.frames.t_camera_s[k]);
      std::vector<omniloc::live::EncoderSample> arrived;
      for (; next < r.encoders.size() && r.encoders.t_encoder_s[next] <= r.frames.t_camera_s[k] + offset; ++next) {
        omniloc::live::EncoderSample e{r.encoders.t_encoder_s[next], {}};
        for (int i = 0; i < r.encoders.wheel_count; ++i) e.ticks.push_back(r.encoders.at(next, i));
        arrived.push_back(std::move(e));
      }
      q.samples.push_back(std::move(arrived));
    }
    return q;
  }();
  return s;
}

void BM_LiveFrameToPose(benchmark::State& state) {
  const Sequence& s = sequence();
  omniloc::live::LiveOptions o;
  o.time_offset_s = s.sim->config.camera.time_offset_s;
  o.radius_sigma = 0.03;
  for (auto _ : state) {
    omniloc::live::LiveTracker live(s.sim->config.nominal, s.sim->camera, o);
    for (size_t k = 0; k < s.frames.size(); ++k) {
      for (const auto& e : s.samples[k]) live.addEncoder(e);
      benchmark::DoNotOptimize(live.addFrame(s.frames[k], s.t_camera_s[k]));
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * s.frames.size()));
}

void BM_TrackerOnly(benchmark::State& state) {
  const Sequence& s = sequence();
  for (auto _ : state) {
    omniloc::vision::LedTracker tracker(s.sim->camera, s.sim->config.nominal);
    for (size_t k = 0; k < s.frames.size(); ++k) benchmark::DoNotOptimize(tracker.track(s.frames[k], s.t_camera_s[k]));
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * s.frames.size()));
}

void BM_DecodeFfv1(benchmark::State& state) {
  const Sequence& s = sequence();
  cv::Mat frame;
  for (auto _ : state) {
    cv::VideoCapture cap(s.video.string(), cv::CAP_FFMPEG);
    size_t n = 0;
    while (cap.read(frame)) ++n;
    if (n != s.frames.size()) state.SkipWithError("decoded frame count differs");
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * s.frames.size()));
}

BENCHMARK(BM_LiveFrameToPose)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TrackerOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeFfv1)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  std::error_code ec;
  std::filesystem::remove(sequence().video, ec);
  return 0;
}
