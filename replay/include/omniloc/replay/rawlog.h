#pragma once
// MRPT rawlog export (observations-only format, mrpt::obs::CRawlog): one
// mrpt::obs::CObservationOdometry per pose of `odometry` (absolute pose, timestamp t on the
// encoder clock as mrpt::Clock::fromDouble(t)) and one mrpt::obs::CObservationImage per video
// frame (timestamp t_camera + offset; intrinsics and plumb-bob distortion of camera.yaml; the
// image stored externally as the PNG file named in `image_files`, relative to the folder
// "<rawlog name>_Images" beside the rawlog, MRPT's convention), merged in time order.
// Sensor labels "ODOMETRY" and "CEILING_CAMERA".

#include <omniloc/data/camera.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/trajectory.h>

#include <filesystem>
#include <string>
#include <vector>

namespace omniloc::replay {

// image_files: one per frame (empty: no image observations). Throws std::runtime_error when
// the file cannot be written.
void writeRawlog(const data::Trajectory& odometry, const data::FrameLog& frames, double time_offset_s,
                 const data::CameraModel& camera, const std::vector<std::string>& image_files,
                 const std::filesystem::path& path);

}  // namespace omniloc::replay
