#pragma once
// Tracks a dataset's ceiling video: frame k of the video file is row k of frames.csv (dropped
// frames are gaps in its frame column, not in the file); poses come out on the camera clock
// plus time_offset_s (t_encoder = t_camera + camera_time_offset, docs/dataset.md).

#include <omniloc/data/camera.h>
#include <omniloc/data/error.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/vision/tracker.h>
#include <omniloc/vision/video_reader.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace omniloc::vision {

struct TrackSummary {
  size_t frames = 0, three_leds = 0, two_leds = 0, apriltag = 0, no_pose = 0, full_searches = 0;
  size_t posed() const { return three_leds + two_leds + apriltag; }
  double decode_s = 0, track_s = 0;  // time spent decoding (summed over the decoders) and tracking
  std::string decoding;              // VideoReader::describe()
  std::vector<TrackResult> results;  // one per frame, in file order
  std::optional<data::InputError> truncated;  // the video ended before frames.csv: frames read are kept
};

// One line: "tracked N frames: P poses (x %; a from three LEDs, b from two), c without, d full
// searches", or for the AprilTag "tracked N frames: P poses (x %) from the AprilTag, c without".
std::string describe(const TrackSummary& summary);

struct TrackVideoOptions {
  TrackerOptions tracker;
  VideoReaderOptions reader;  // decoding (tracking_image is set); the poses do not depend on its decoders
  double time_offset_s = 0;   // added to the camera times of the poses
  // Checked before each frame: tracking stops there when it is true (summary->frames says where).
  const std::atomic<bool>* stop = nullptr;
  // Called after each frame is tracked: frame k of the file (the image the tracker saw) and its result.
  std::function<void(size_t k, const cv::Mat& frame, const TrackResult& result)> on_frame;
};

// The one video-tracking loop of omniloc (track, calibrate, replay): decoding threads
// (VideoReader) feed the LED tracker on the caller's thread in file order. Throws
// data::InputError naming the file: video unreadable, frame count or size different from
// frames.csv / camera.yaml. A video that ends before frames.csv does (truncated file) is thrown
// too without a summary; with one, the frames read are tracked and returned and the error is
// left in summary->truncated for the caller to report.
data::Trajectory trackVideo(const std::filesystem::path& video, const data::FrameLog& frames,
                            const std::filesystem::path& frames_file, const data::CameraModel& camera,
                            const std::filesystem::path& camera_file, const data::Platform& platform,
                            const TrackVideoOptions& options = {}, TrackSummary* summary = nullptr);

}  // namespace omniloc::vision
