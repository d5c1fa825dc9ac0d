#pragma once
// What a pose source from images provides, whatever the marker: per frame the platform pose
// T_world_body (x [m], y [m], phi [rad], world frame on the LED / marker plane) with its
// covariance, and the detections behind it (TrackResult: the report's and the live overlay's
// markers), frames in time order. `omniloc track`, `replay`, `live` and the simulator's closed
// loop take their tracker from makePoseTracker. The interface, PoseTracker, is declared in
// tracker.h beside the LED tracker that implements it.

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>
#include <omniloc/vision/tracker.h>

#include <memory>
#include <string>

namespace omniloc::vision {

// The tracker of the platform's marker (Platform::marker): the three-LED tracker (tracker.h)
// or the AprilTag tracker (apriltag_tracker.h). Throws data::InputError naming platform.yaml's
// field when the platform does not describe its marker (no led_positions, no apriltag).
// The check of makePoseTracker alone, naming `platform_file`: the platform's marker needs
// led_positions (LEDs) or the apriltag entry (AprilTag).
void requireMarker(const data::Platform& platform, const std::string& platform_file);

std::unique_ptr<PoseTracker> makePoseTracker(const data::CameraModel& camera, const data::Platform& platform,
                                             const TrackerOptions& options = {});

}  // namespace omniloc::vision
