#include <omniloc/data/error.h>
#include <omniloc/vision/pose_tracker.h>

namespace omniloc::vision {

std::unique_ptr<PoseTracker> makePoseTracker(const data::CameraModel& camera, const data::Platform& platform,
                                             const TrackerOptions& options) {
  if (!platform.led_positions_body_m)
    throw data::InputError("platform.yaml", 0, "led_positions", "missing: needed to track the LEDs");
  return std::make_unique<LedTracker>(camera, platform, options);
}

}  // namespace omniloc::vision
