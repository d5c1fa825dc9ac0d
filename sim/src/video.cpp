#include <omniloc/render/camera_render.h>
#include <omniloc/sim/simulator.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <future>
#include <random>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "camera_effects.h"

namespace omniloc::sim {

data::CameraModel simCamera(const ScenarioConfig& c) {
  data::CameraModel camera = render::defaultCeilingCamera(c.nominal.led_height_m);
  camera.rolling_shutter_readout_s = c.camera.rolling_shutter_readout_s;
  return camera;
}

Eigen::Vector3d distractorWorld(const CameraSimParams& cam, double t) {
  const double a = cam.distractor_rate_radps * t;
  return {cam.distractor_radius_m * std::cos(a), 0.8 * cam.distractor_radius_m * std::sin(a), cam.distractor_height_m};
}

cv::Mat renderSimFrame(const ScenarioConfig& c, const SimResult& r, const data::CameraModel& camera, size_t k) {
  const render::CameraEffects fx = cameraEffects(c.camera);
  const int steps = std::max(1, static_cast<int>(std::lround(c.camera.exposure_s / c.dt_s)));
  const double t = r.frames.t_camera_s[k] + c.camera.time_offset_s;  // exposure middle, encoder clock
  render::FrameScene scene;
  for (int s = 0; s <= steps; ++s) {
    mrpt::math::TPose2D pose;
    const double ts = t - 0.5 * c.camera.exposure_s + c.camera.exposure_s * s / steps;
    if (!data::interpolate(r.truth_1khz, ts, pose)) throw std::logic_error("renderSimFrame: frame outside the simulated time");
    scene.T_world_body_exposure.push_back(pose);
  }
  for (const Interval& o : r.occlusions)
    if (t >= o.t_start_s && t <= o.t_end_s) scene.led_visible[static_cast<size_t>(o.index - 1)] = false;
  scene.distractors_world = {distractorWorld(c.camera, t)};
  if (camera.rolling_shutter_readout_s > 0) {
    // Rows are exposed up to half the readout before and after the frame time; before the
    // first and after the last physics step the platform is taken where it was then.
    const double t0 = r.truth_1khz.t_s.front(), t1 = r.truth_1khz.t_s.back();
    scene.T_world_body_at = [&r, t, t0, t1](double dt) {
      mrpt::math::TPose2D pose;
      data::interpolate(r.truth_1khz, std::clamp(t + dt, t0, t1), pose);
      return pose;
    };
    scene.exposure_s = c.camera.exposure_s;
  }
  // Frame k: its own noise generator (seed, k), so the video does not depend on threading.
  std::seed_seq seq{static_cast<uint32_t>(c.seed), static_cast<uint32_t>(c.seed >> 32), static_cast<uint32_t>(k)};
  std::mt19937 rng(seq);
  const cv::Mat image = render::renderFrame(camera, c.nominal, scene, fx, rng);
  return c.camera.codec == VideoCodec::kMjpg ? mjpgLuma(image, c.camera.mjpg_quality) : image;
}

cv::Mat mjpgLuma(const cv::Mat& gray, int quality, size_t* jpeg_bytes) {
  CV_Assert(gray.type() == CV_8UC1);
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);  // a USB camera's colour frame: white LEDs, neutral chroma
  std::vector<uchar> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality}))
    throw std::runtime_error("mjpgLuma: JPEG encoding failed");
  if (jpeg_bytes) *jpeg_bytes = jpeg.size();
  return cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
}

size_t writeVideo(const ScenarioConfig& c, const SimResult& r, const std::filesystem::path& out, bool progress) {
  std::filesystem::create_directories(out);
  const data::CameraModel camera = simCamera(c);
  data::writeCamera(camera, out / "camera.yaml");
  const std::filesystem::path path = out / "video.mkv";
  if (c.camera.bit_depth != 8)
    throw std::runtime_error(path.string() + ": bit_depth " + std::to_string(c.camera.bit_depth) +
                             ": OpenCV 4.6's FFmpeg writer takes 8-bit frames only (16-bit frames: renderSimFrame)");
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), c.camera.fps,
                         cv::Size(camera.image_width, camera.image_height), false);
  if (!writer.isOpened()) throw std::runtime_error(path.string() + ": cannot open an FFV1 video writer");
  const bool bar = progress && isatty(fileno(stderr));
  const size_t n = r.frames.size();
  auto renderOne = [&](size_t k) { return renderSimFrame(c, r, camera, k); };
  // Chunks rendered on two threads while the previous chunk is encoded.
  constexpr size_t kChunk = 16;
  auto renderChunk = [&](size_t start) {
    const size_t end = std::min(n, start + kChunk), mid = start + (end - start) / 2;
    std::vector<cv::Mat> out(end - start);
    auto half = std::async(std::launch::async, [&, start, mid] {
      for (size_t k = start; k < mid; ++k) out[k - start] = renderOne(k);
    });
    for (size_t k = mid; k < end; ++k) out[k - start] = renderOne(k);
    half.get();
    return out;
  };
  std::future<std::vector<cv::Mat>> next;
  if (n > 0) next = std::async(std::launch::async, renderChunk, size_t{0});
  for (size_t start = 0; start < n; start += kChunk) {
    const std::vector<cv::Mat> chunk = next.get();
    if (start + kChunk < n) next = std::async(std::launch::async, renderChunk, start + kChunk);
    for (const cv::Mat& image : chunk) writer.write(image);
    const size_t done = start + chunk.size();
    if (bar) {
      const int filled = static_cast<int>(40 * done / n);
      std::fprintf(stderr, "\rrendering [%.*s%*s] %3d%% %zu/%zu", filled, "########################################",
                   40 - filled, "", static_cast<int>(100 * done / n), done, n);
      if (done == n) std::fprintf(stderr, "\n");
    }
  }
  writer.release();
  return n;
}

}  // namespace omniloc::sim
