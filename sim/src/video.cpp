#include <omniloc/render/camera_render.h>
#include <omniloc/sim/simulator.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/videoio.hpp>

namespace omniloc::sim {

data::CameraModel simCamera(const ScenarioConfig& c) { return render::defaultCeilingCamera(c.nominal.led_height_m); }

Eigen::Vector3d distractorWorld(const CameraSimParams& cam, double t) {
  const double a = cam.distractor_rate_radps * t;
  return {cam.distractor_radius_m * std::cos(a), 0.8 * cam.distractor_radius_m * std::sin(a), cam.distractor_height_m};
}

size_t writeVideo(const ScenarioConfig& c, const SimResult& r, const std::filesystem::path& out, bool progress) {
  std::filesystem::create_directories(out);
  const data::CameraModel camera = simCamera(c);
  data::writeCamera(camera, out / "camera.yaml");
  const std::filesystem::path path = out / "video.mkv";
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), c.camera.fps,
                         cv::Size(camera.image_width, camera.image_height), false);
  if (!writer.isOpened()) throw std::runtime_error(path.string() + ": cannot open an FFV1 video writer");
  render::CameraEffects fx;
  fx.reflections_world = c.camera.reflections_world;
  fx.noise_sigma = c.camera.noise_sigma;
  std::mt19937 rng(static_cast<std::mt19937::result_type>(c.seed * 2654435761u + 17u));
  const bool bar = progress && isatty(fileno(stderr));
  const size_t n = r.frames.size();
  const int steps = std::max(1, static_cast<int>(std::lround(c.camera.exposure_s / c.dt_s)));
  render::FrameScene scene;
  for (size_t k = 0; k < n; ++k) {
    const double t = r.frames.t_camera_s[k] + c.camera.time_offset_s;  // exposure middle, encoder clock
    scene.T_world_body_exposure.clear();
    for (int s = 0; s <= steps; ++s) {
      mrpt::math::TPose2D pose;
      const double ts = t - 0.5 * c.camera.exposure_s + c.camera.exposure_s * s / steps;
      if (!data::interpolate(r.truth_1khz, ts, pose)) throw std::logic_error("writeVideo: frame outside the simulated time");
      scene.T_world_body_exposure.push_back(pose);
    }
    scene.led_visible = {true, true, true};
    for (const Interval& o : r.occlusions)
      if (t >= o.t_start_s && t <= o.t_end_s) scene.led_visible[static_cast<size_t>(o.index - 1)] = false;
    scene.distractors_world = {distractorWorld(c.camera, t)};
    writer.write(render::renderFrame(camera, c.nominal, scene, fx, rng));
    if (bar && (k % 10 == 0 || k + 1 == n)) {
      const int filled = static_cast<int>(40 * (k + 1) / n);
      std::fprintf(stderr, "\rrendering [%.*s%*s] %3d%% %zu/%zu", filled, "########################################",
                   40 - filled, "", static_cast<int>(100 * (k + 1) / n), k + 1, n);
      if (k + 1 == n) std::fprintf(stderr, "\n");
    }
  }
  writer.release();
  return n;
}

}  // namespace omniloc::sim
