#pragma once
// The platform, camera and estimator options of a live run, from the flags (runLive and
// runRobotLoop).

#include <omniloc/live/live.h>

#include <optional>

namespace omniloc::live {

struct LiveModels {
  data::Platform platform;           // calibrated with --calib
  data::Platform recorded_platform;  // the uncalibrated model, as recordings keep it
  std::optional<data::CameraModel> camera;
  LiveOptions options;
};

// sim: the run behind sim: sources (its models), else --platform / --camera-model (the latter
// only when with_camera). Throws data::InputError for missing or bad files.
LiveModels loadLiveModels(const LiveConfig& config, const SimRun* sim, bool with_camera);

// One headless pose line on stdout, flushed: TUM `t x y z qx qy qz qw` at the precision of
// `omniloc track --out`.
void printTumLine(double t_s, const Eigen::Vector3d& x_world);

}  // namespace omniloc::live
