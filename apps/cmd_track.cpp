#include <omniloc/data/calibration.h>
#include <omniloc/data/camera.h>
#include <omniloc/data/error.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/vision/pose_tracker.h>
#include <omniloc/vision/track_video.h>

#include <filesystem>
#include <fstream>
#include <optional>

#include <fmt/format.h>
#include <fmt/os.h>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {

namespace {
// A camera clock that jumps forward is accepted (t still increases) but reported.
void warnClockJumps(const data::FrameLog& frames, const std::filesystem::path& frames_file) {
  for (size_t k : data::frameClockJumps(frames))
    spdlog::warn("{}:{}: t: camera clock jumps: {:.6f} s after {:.6f} s for {} frame(s); poses from here keep "
                 "these times",
                 frames_file.string(), k + 2, frames.t_camera_s[k], frames.t_camera_s[k - 1],
                 frames.frame[k] - frames.frame[k - 1]);
}
}  // namespace

Command addTrackCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "track",
      "Track the platform's three LEDs in a dataset's ceiling video (video.*, frames.csv,\n"
      "camera.yaml, platform.yaml with led_positions and led_height) and write one pose per\n"
      "frame that has one to --out (TUM). Times are on the camera clock unless --time-offset\n"
      "(or --calib with camera_time_offset) moves them to the encoder clock. Frames with fewer\n"
      "than two identified LEDs, or two without a track, get no pose (see --log).\n"
      "Example: omniloc track runs/sim-01 --out out/camera.tum --log out/track.csv");
  auto dataset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto log = std::make_shared<std::string>();
  auto calib = std::make_shared<std::string>();
  auto offset = std::make_shared<std::optional<double>>();
  cmd->add_option("DATASET", *dataset, "Dataset folder (docs/dataset.md)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output trajectory (TUM), e.g. camera.tum")->required();
  cmd->add_option("--time-offset", *offset, "t_encoder - t_camera [s]; poses on the encoder clock");
  cmd->add_option("--calib", *calib, "calib.yaml whose camera_time_offset to apply")->check(CLI::ExistingFile);
  cmd->add_option("--log", *log,
                  "Per-frame CSV: status, pose, covariance, LEDs used, the Cramer-Rao bound of the pose from the\n"
                  "fitted spots (crb_x, crb_y [m^2], crb_phi [rad^2]; vision/cramer_rao.h), reason");
  auto decoders = std::make_shared<int>(0);
  cmd->add_option("--decoders", *decoders,
                  "Video decoding threads: 0 one per hardware thread for intra-only codecs (FFV1, MJPG), 1 one\n"
                  "(the poses are the same)")
      ->capture_default_str()->check(CLI::Range(0, 64));
  auto mjpg_colour = std::make_shared<bool>(false);
  addMjpgColourFlag(cmd, *mjpg_colour);
  auto tracker = std::make_shared<vision::TrackerOptions>();
  addTrackerFlags(cmd, *tracker);
  return {cmd, [=]() {
    namespace fs = std::filesystem;
    const fs::path folder = *dataset;
    const data::Platform platform = data::readPlatform(folder / "platform.yaml");
    vision::requireMarker(platform, (folder / "platform.yaml").string());
    const fs::path camera_file = folder / "camera.yaml", frames_file = folder / "frames.csv";
    if (!fs::exists(camera_file)) throw data::InputError(camera_file.string(), 0, "", "missing");
    if (!fs::exists(frames_file)) throw data::InputError(frames_file.string(), 0, "", "missing");
    const data::CameraModel camera = data::readCamera(camera_file);
    const data::FrameLog frames = data::readFrames(frames_file);
    std::optional<fs::path> video;
    for (const fs::directory_entry& e : fs::directory_iterator(folder))
      if (e.is_regular_file() && e.path().stem() == "video") video = e.path();
    if (!video) throw data::InputError((folder / "video.*").string(), 0, "", "no video file in the dataset");
    if (offset->has_value() && !calib->empty())
      throw std::invalid_argument("--time-offset and --calib both give the time offset: pass one");
    double time_offset = offset->value_or(0.0);
    if (!calib->empty()) {
      const data::Calibration c = data::readCalibration(*calib);
      if (!c.camera_time_offset_s) throw data::InputError(*calib, 0, "camera_time_offset", "missing");
      time_offset = *c.camera_time_offset_s;
    }
    warnClockJumps(frames, frames_file);
    vision::TrackSummary summary;
    vision::TrackVideoOptions to;
    to.tracker = *tracker;
    to.tracker.cramer_rao = !log->empty();  // the log's crb_* columns
    to.reader.decoders = *decoders;
    to.reader.mjpg_luma = !*mjpg_colour;
    to.time_offset_s = time_offset;
    const data::Trajectory trajectory =
        vision::trackVideo(*video, frames, frames_file, camera, camera_file, platform, to, &summary);
    if (fs::path(*out).has_parent_path()) fs::create_directories(fs::path(*out).parent_path());
    data::writeTum(trajectory, *out);
    if (!log->empty()) {
      auto f = fmt::output_file(*log);
      f.print("frame,t_camera,status,x,y,phi,var_x,var_y,var_phi,led1,led2,led3,full_search,crb_x,crb_y,crb_phi,"
              "reason\n");
      for (size_t k = 0; k < summary.results.size(); ++k) {
        const vision::TrackResult& r = summary.results[k];
        const char* status = r.status == vision::TrackStatus::kThreeLeds ? "three_leds"
                             : r.status == vision::TrackStatus::kTwoLeds ? "two_leds"
                             : r.status == vision::TrackStatus::kAprilTag ? "apriltag" : "no_pose";
        const std::string crb = r.pose_bound ? fmt::format("{:.4e},{:.4e},{:.4e}", (*r.pose_bound)(0, 0),
                                                           (*r.pose_bound)(1, 1), (*r.pose_bound)(2, 2))
                                             : ",,";
        if (r.has_pose())
          f.print("{},{:.6f},{},{:.7f},{:.7f},{:.7f},{:.4e},{:.4e},{:.4e},{:d},{:d},{:d},{:d},{},\n", frames.frame[k],
                  frames.t_camera_s[k], status, r.T_world_body.x, r.T_world_body.y, r.T_world_body.phi,
                  r.covariance(0, 0), r.covariance(1, 1), r.covariance(2, 2), r.led_used[0], r.led_used[1],
                  r.led_used[2], r.full_search, crb);
        else
          f.print("{},{:.6f},{},,,,,,,0,0,0,{:d},,,,\"{}\"\n", frames.frame[k], frames.t_camera_s[k], status,
                  r.full_search, r.reason);
      }
    }
    const double n = static_cast<double>(std::max<size_t>(summary.frames, 1));
    fmt::print("{}\n", vision::describe(summary));
    fmt::print("time per frame: decode {:.3f} ms (summed over the decoders: {}), track {:.3f} ms\n",
               1e3 * summary.decode_s / n, summary.decoding, 1e3 * summary.track_s / n);
    fmt::print("wrote {} ({} poses, {} clock)\n", *out, trajectory.size(),
               offset->has_value() || !calib->empty() ? "encoder" : "camera");
    // A truncated video: what was tracked up to the cut is written above, and the run still fails.
    if (summary.truncated) {
      spdlog::error("{} frames of {} tracked and written; the rest of frames.csv has no video", summary.frames,
                    frames.size());
      throw *summary.truncated;
    }
    return 0;
  }};
}

}  // namespace omniloc::apps
