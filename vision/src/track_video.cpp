#include <omniloc/vision/track_video.h>

#include <omniloc/vision/pose_tracker.h>

#include <omniloc/data/error.h>
#include <omniloc/vision/video_reader.h>

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

namespace omniloc::vision {

data::Trajectory trackVideo(const std::filesystem::path& video, const data::FrameLog& frames,
                            const std::filesystem::path& frames_file, const data::CameraModel& camera,
                            const std::filesystem::path& camera_file, const data::Platform& platform,
                            const TrackVideoOptions& options, TrackSummary* summary) {
  requireMarker(platform, "platform.yaml");
  VideoReaderOptions ro = options.reader;
  ro.tracking_image = true;
  VideoReader reader(video, frames.size(), ro);
  const std::unique_ptr<PoseTracker> tracker = makePoseTracker(camera, platform, options.tracker);
  TrackSummary local;
  TrackSummary& s = summary ? *summary : local;
  s = {};
  data::Trajectory out;
  cv::Mat frame;
  using clock = std::chrono::steady_clock;
  for (size_t k = 0;; ++k) {
    if (options.stop && options.stop->load()) break;
    const bool ok = reader.read(frame);
    const auto t1 = clock::now();
    if (!ok) {
      if (k < frames.size()) {
        data::InputError e(video.string(), 0, "",
                           fmt::format("video ends after {} frames but {} lists {}", k,
                                       frames_file.filename().string(), frames.size()));
        if (!summary) throw e;
        s.truncated = e;
      }
      break;
    }
    if (k >= frames.size())
      throw data::InputError(frames_file.string(), static_cast<int>(frames.size()) + 1, "frame",
                             fmt::format("{} has more frames than the {} listed", video.filename().string(), frames.size()));
    if (frame.cols != camera.image_width || frame.rows != camera.image_height)
      throw data::InputError(camera_file.string(), 0, "image_width",
                             fmt::format("{}x{} but {} frame {} is {}x{}", camera.image_width, camera.image_height,
                                         video.filename().string(), k, frame.cols, frame.rows));
    const double t = frames.t_camera_s[k];
    TrackResult r = tracker->track(frame, t);
    s.track_s += std::chrono::duration<double>(clock::now() - t1).count();
    ++s.frames;
    s.full_searches += r.full_search;
    if (r.status == TrackStatus::kThreeLeds) ++s.three_leds;
    else if (r.status == TrackStatus::kTwoLeds) ++s.two_leds;
    else if (r.status == TrackStatus::kAprilTag) ++s.apriltag;
    else ++s.no_pose;
    if (r.has_pose()) out.push_back(t + options.time_offset_s, r.T_world_body);
    if (options.on_frame) options.on_frame(k, frame, r);
    s.results.push_back(std::move(r));
  }
  s.decode_s = reader.decodeSeconds();
  s.decoding = reader.describe();
  return out;
}

std::string describe(const TrackSummary& s) {
  const double percent = 100.0 * static_cast<double>(s.posed()) / static_cast<double>(std::max<size_t>(s.frames, 1));
  if (s.apriltag > 0)
    return fmt::format("tracked {} frames: {} poses ({:.2f} %) from the AprilTag, {} without", s.frames, s.posed(),
                       percent, s.no_pose);
  return fmt::format("tracked {} frames: {} poses ({:.2f} %; {} from three LEDs, {} from two), {} without, {} full searches",
                     s.frames, s.posed(), percent, s.three_leds, s.two_leds, s.no_pose, s.full_searches);
}

}  // namespace omniloc::vision
