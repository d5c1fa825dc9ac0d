#include <omniloc/data/error.h>
#include <omniloc/vision/apriltag_tracker.h>
#include <omniloc/vision/pose_tracker.h>

namespace omniloc::vision {

void requireMarker(const data::Platform& platform, const std::string& platform_file) {
  if (platform.marker == data::MarkerKind::kAprilTag) {
    if (!platform.apriltag) throw data::InputError(platform_file, 0, "apriltag", "missing: needed to track the AprilTag");
  } else if (!platform.led_positions_body_m) {
    throw data::InputError(platform_file, 0, "led_positions", "missing: needed to track the LEDs");
  }
}

std::unique_ptr<PoseTracker> makePoseTracker(const data::CameraModel& camera, const data::Platform& platform,
                                             const TrackerOptions& options) {
  requireMarker(platform, "platform.yaml");
  if (platform.marker == data::MarkerKind::kAprilTag) return std::make_unique<AprilTagTracker>(camera, platform, options);
  return std::make_unique<LedTracker>(camera, platform, options);
}

}  // namespace omniloc::vision
