// Per-frame cost of the LED tracker on rendered 640x480 8-bit frames (default camera: noise
// 2 DN, 8 ms blur, distortion, tilt), against peers on the same frames in the same run:
// cv::SimpleBlobDetector, blur + threshold + connectedComponentsWithStats, AprilTag 3 tag36h11
// (one tag on a frame of the same size and noise), and touching every pixel once.
// Decoding is excluded: frames are rendered into memory first. Arg 2 of the tracker and
// connected-components benchmarks: issue 16's camera (LED peak 1.3 x full scale, sigma 1.6 px,
// noise 2.5 DN, 4 ms blur), whose clipped spots take the censored fit (detector.h).
// BM_AprilTagTracker: the AprilTag tracker (apriltag_tracker.h) per frame on the same poses and
// camera, the platform carrying a 0.24 m tag36h11 instead of the LEDs (render::addAprilTag).

#include <omniloc/render/camera_render.h>
#include <omniloc/vision/apriltag_tracker.h>
#include <omniloc/vision/detector.h>
#include <omniloc/vision/tracker.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag.h>
#include <tag36h11.h>
}

namespace {

using namespace omniloc;

constexpr double kLedHeight = 0.3;
constexpr int kFrames = 150;

mrpt::math::TPose2D truthAt(double t) {
  return {0.55 * std::sin(2 * M_PI * t / 9.0), 0.4 * std::sin(2 * M_PI * t / 4.5 + 0.3),
          std::remainder(1.2 * std::sin(2 * M_PI * t / 7.0) + 0.25 * t, 2 * M_PI)};
}

struct Fixture {
  data::CameraModel camera = render::defaultCeilingCamera(kLedHeight);
  data::Platform platform;
  std::vector<cv::Mat> frames, saturated_frames;
  std::vector<double> t_s;
  cv::Mat apriltag_frame;
  data::Platform tag_platform;
  std::vector<cv::Mat> tag_frames;
  Fixture() {
    platform.led_positions_body_m = render::defaultLedPositions();
    platform.led_height_m = kLedHeight;
    render::CameraEffects fx;
    for (int k = 0; k < kFrames; ++k) t_s.push_back(k / 30.0);
    // kFrames frames at t_s, exposure_s of blur, noise seeded 1.
    auto sequence = [&](const data::Platform& p, const render::CameraEffects& e, double exposure_s) {
      std::vector<cv::Mat> out;
      std::mt19937 rng(1);
      for (double t : t_s) {
        render::FrameScene s;
        s.T_world_body_exposure = {truthAt(t - exposure_s / 2), truthAt(t), truthAt(t + exposure_s / 2)};
        out.push_back(render::renderFrame(camera, p, s, e, rng).clone());
      }
      return out;
    };
    frames = sequence(platform, fx, 0.008);
    render::CameraEffects sat = fx;
    sat.led_peak = 1.3 * 255, sat.spot_sigma_px = 1.6, sat.noise_sigma = 2.5;
    saturated_frames = sequence(platform, sat, 0.004);
    tag_platform.led_height_m = kLedHeight;
    tag_platform.marker = data::MarkerKind::kAprilTag;
    tag_platform.apriltag = data::AprilTagMarker{};
    tag_platform.apriltag->size_m = 0.24;
    tag_frames = sequence(tag_platform, fx, 0.008);
    // A 10x10-cell tag36h11 (id 0) 200 px wide, on the same background and noise.
    apriltag_family_t* family = tag36h11_create();
    image_u8_t* tag = apriltag_to_image(family, 0);
    cv::Mat cells(tag->height, tag->width, CV_8U, tag->buf, static_cast<size_t>(tag->stride));
    cv::Mat big;
    cv::resize(cells, big, cv::Size(200, 200), 0, 0, cv::INTER_NEAREST);
    cv::Mat f(480, 640, CV_32F, cv::Scalar(15));
    cv::Mat bigf;
    big.convertTo(bigf, CV_32F, 165.0 / 255.0, 15.0);
    bigf.copyTo(f(cv::Rect(220, 140, 200, 200)));
    cv::Mat noise(f.size(), CV_32F);
    cv::RNG(2).fill(noise, cv::RNG::NORMAL, 0, fx.noise_sigma);
    f += noise;
    f.convertTo(apriltag_frame, CV_8U);
    std::free(tag->buf);  // image_u8_destroy is not exported by Debian's libapriltag 3.3
    std::free(tag);
    tag36h11_destroy(family);
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

const std::vector<cv::Mat>& bgrFrames() {
  static const std::vector<cv::Mat> bgr = [] {
    std::vector<cv::Mat> out;
    for (const cv::Mat& m : fixture().frames) {
      cv::Mat c;
      cv::cvtColor(m, c, cv::COLOR_GRAY2BGR);
      out.push_back(c);
    }
    return out;
  }();
  return bgr;
}

// Arg 0: gray frames; 1: the same as BGR (what cv::VideoCapture delivers); 2: issue 16's camera.
const std::vector<cv::Mat>& framesOf(int64_t arg) {
  return arg == 1 ? bgrFrames() : arg == 2 ? fixture().saturated_frames : fixture().frames;
}

// Tracking mode: one frame after the other; the tracker is primed (outside the timing) when
// the sequence wraps. Arg: framesOf.
void BM_TrackerTrackingMode(benchmark::State& state) {
  const Fixture& f = fixture();
  const std::vector<cv::Mat>& frames = framesOf(state.range(0));
  auto tracker = std::make_unique<vision::LedTracker>(f.camera, f.platform);
  tracker->track(frames[0], f.t_s[0]);
  size_t k = 1, poses = 0, full = 0, n = 0;
  for (auto _ : state) {
    if (k == frames.size()) {
      state.PauseTiming();
      tracker = std::make_unique<vision::LedTracker>(f.camera, f.platform);
      tracker->track(frames[0], f.t_s[0]);
      k = 1;
      state.ResumeTiming();
    }
    const vision::TrackResult r = tracker->track(frames[k], f.t_s[k]);
    poses += r.has_pose(), full += r.full_search, ++n, ++k;
  }
  state.counters["pose_rate"] = static_cast<double>(poses) / static_cast<double>(n);
  state.counters["full_search_rate"] = static_cast<double>(full) / static_cast<double>(n);
}
BENCHMARK(BM_TrackerTrackingMode)->Arg(0)->Arg(1)->Arg(2);

// Full search: a fresh track on every frame (detection of every spot, identification, pose).
// Arg: framesOf.
void BM_TrackerFullSearch(benchmark::State& state) {
  const Fixture& f = fixture();
  const std::vector<cv::Mat>& frames = framesOf(state.range(0));
  vision::LedTracker tracker(f.camera, f.platform);
  size_t k = 0, poses = 0, n = 0;
  for (auto _ : state) {
    tracker.reset();
    poses += tracker.track(frames[k], f.t_s[k]).has_pose(), ++n;
    k = (k + 1) % frames.size();
  }
  state.counters["pose_rate"] = static_cast<double>(poses) / static_cast<double>(n);
}
BENCHMARK(BM_TrackerFullSearch)->Arg(0)->Arg(1)->Arg(2);

void BM_DetectSpotsFullFrame(benchmark::State& state) {
  const Fixture& f = fixture();
  size_t k = 0, spots = 0, n = 0;
  for (auto _ : state) {
    spots += vision::detectSpots(f.frames[k]).size(), ++n;
    k = (k + 1) % f.frames.size();
  }
  state.counters["spots"] = static_cast<double>(spots) / static_cast<double>(n);
}
BENCHMARK(BM_DetectSpotsFullFrame);

void BM_SimpleBlobDetector(benchmark::State& state) {
  const Fixture& f = fixture();
  cv::SimpleBlobDetector::Params p;
  p.filterByColor = true;
  p.blobColor = 255;
  p.minThreshold = 40;
  p.maxThreshold = 200;
  p.thresholdStep = 20;
  p.filterByArea = true;
  p.minArea = 3;
  p.maxArea = 400;
  p.filterByCircularity = p.filterByConvexity = p.filterByInertia = false;
  const cv::Ptr<cv::SimpleBlobDetector> detector = cv::SimpleBlobDetector::create(p);
  std::vector<cv::KeyPoint> keypoints;
  size_t k = 0, spots = 0, n = 0;
  for (auto _ : state) {
    detector->detect(f.frames[k], keypoints);
    spots += keypoints.size(), ++n;
    k = (k + 1) % f.frames.size();
  }
  state.counters["spots"] = static_cast<double>(spots) / static_cast<double>(n);
}
BENCHMARK(BM_SimpleBlobDetector);

void BM_BlurThresholdConnectedComponents(benchmark::State& state) {
  const std::vector<cv::Mat>& frames = framesOf(state.range(0));
  cv::Mat blurred, binary, labels, stats, centroids;
  size_t k = 0, spots = 0, n = 0;
  for (auto _ : state) {
    cv::GaussianBlur(frames[k], blurred, cv::Size(5, 5), 0);
    cv::threshold(blurred, binary, 60, 255, cv::THRESH_BINARY);
    spots += static_cast<size_t>(cv::connectedComponentsWithStats(binary, labels, stats, centroids) - 1), ++n;
    k = (k + 1) % frames.size();
  }
  state.counters["spots"] = static_cast<double>(spots) / static_cast<double>(n);
}
BENCHMARK(BM_BlurThresholdConnectedComponents)->Arg(0)->Arg(2);

void BM_AprilTag36h11(benchmark::State& state) {
  const Fixture& f = fixture();
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->nthreads = 1;
  image_u8_t img{f.apriltag_frame.cols, f.apriltag_frame.rows, static_cast<int32_t>(f.apriltag_frame.step),
                 f.apriltag_frame.data};
  size_t found = 0, n = 0;
  for (auto _ : state) {
    zarray_t* detections = apriltag_detector_detect(detector, &img);
    found += static_cast<size_t>(zarray_size(detections)), ++n;
    apriltag_detections_destroy(detections);
  }
  state.counters["tags"] = static_cast<double>(found) / static_cast<double>(n);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
}
BENCHMARK(BM_AprilTag36h11);

// The AprilTag tracker in tracking mode: one frame after the other (the tag searched in the
// window around its last pose); primed outside the timing when the sequence wraps.
void BM_AprilTagTrackerTrackingMode(benchmark::State& state) {
  const Fixture& f = fixture();
  auto tracker = std::make_unique<vision::AprilTagTracker>(f.camera, f.tag_platform);
  tracker->track(f.tag_frames[0], f.t_s[0]);
  size_t k = 1, poses = 0, full = 0, n = 0;
  for (auto _ : state) {
    if (k == f.tag_frames.size()) {
      state.PauseTiming();
      tracker = std::make_unique<vision::AprilTagTracker>(f.camera, f.tag_platform);
      tracker->track(f.tag_frames[0], f.t_s[0]);
      k = 1;
      state.ResumeTiming();
    }
    const vision::TrackResult r = tracker->track(f.tag_frames[k], f.t_s[k]);
    poses += r.has_pose(), full += r.full_search, ++n, ++k;
  }
  state.counters["pose_rate"] = static_cast<double>(poses) / static_cast<double>(n);
  state.counters["full_search_rate"] = static_cast<double>(full) / static_cast<double>(n);
}
BENCHMARK(BM_AprilTagTrackerTrackingMode);

// The AprilTag tracker on the tag frames, every frame a full-frame detection. Arg: quad_decimate.
void BM_AprilTagTracker(benchmark::State& state) {
  const Fixture& f = fixture();
  vision::TrackerOptions o;
  o.apriltag.quad_decimate = static_cast<double>(state.range(0));
  vision::AprilTagTracker tracker(f.camera, f.tag_platform, o);
  size_t k = 0, poses = 0, n = 0;
  for (auto _ : state) {
    tracker.reset();
    poses += tracker.track(f.tag_frames[k], f.t_s[k]).has_pose(), ++n;
    k = (k + 1) % f.tag_frames.size();
  }
  state.counters["pose_rate"] = static_cast<double>(poses) / static_cast<double>(n);
}
BENCHMARK(BM_AprilTagTracker)->Arg(1)->Arg(2);

void BM_TouchEveryPixel(benchmark::State& state) {
  const Fixture& f = fixture();
  size_t k = 0;
  for (auto _ : state) {
    const cv::Mat& m = f.frames[k];
    uint32_t sum = 0;
    for (int r = 0; r < m.rows; ++r) {
      const uint8_t* p = m.ptr<uint8_t>(r);
      for (int c = 0; c < m.cols; ++c) sum += p[c];
    }
    benchmark::DoNotOptimize(sum);
    k = (k + 1) % f.frames.size();
  }
}
BENCHMARK(BM_TouchEveryPixel);

}  // namespace

BENCHMARK_MAIN();
