#include <omniloc/replay/rawlog.h>

#include <stdexcept>

#include <mrpt/obs/CObservationImage.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CRawlog.h>

namespace omniloc::replay {

void writeRawlog(const data::Trajectory& odometry, const data::FrameLog& frames, double time_offset_s,
                 const data::CameraModel& camera, const std::vector<std::string>& image_files,
                 const std::filesystem::path& path) {
  mrpt::img::TCamera params;
  params.ncols = static_cast<uint32_t>(camera.image_width);
  params.nrows = static_cast<uint32_t>(camera.image_height);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) params.intrinsicParams(r, c) = camera.camera_matrix(r, c);
  params.distortion = mrpt::img::DistortionModel::plumb_bob;
  for (int i = 0; i < 5; ++i) params.dist[static_cast<size_t>(i)] = camera.distortion(i);
  mrpt::obs::CRawlog log;
  size_t f = 0;
  auto add_image = [&](size_t k) {
    auto obs = mrpt::obs::CObservationImage::Create();
    obs->sensorLabel = "CEILING_CAMERA";
    obs->timestamp = mrpt::Clock::fromDouble(frames.t_camera_s[k] + time_offset_s);
    obs->cameraParams = params;
    obs->image.setExternalStorage(image_files[k]);
    log.insert(obs);
  };
  const bool images = !image_files.empty();
  if (images && image_files.size() != frames.size())
    throw std::invalid_argument("writeRawlog: one image file per frame expected");
  for (size_t k = 0; k < odometry.size(); ++k) {
    for (; images && f < frames.size() && frames.t_camera_s[f] + time_offset_s <= odometry.t_s[k]; ++f) add_image(f);
    auto obs = mrpt::obs::CObservationOdometry::Create();
    obs->sensorLabel = "ODOMETRY";
    obs->timestamp = mrpt::Clock::fromDouble(odometry.t_s[k]);
    const mrpt::math::TPose2D& p = odometry.T_world_body[k];
    obs->odometry = mrpt::poses::CPose2D(p.x, p.y, p.phi);
    log.insert(obs);
  }
  for (; images && f < frames.size(); ++f) add_image(f);
  if (!log.saveToRawLogFile(path.string())) throw std::runtime_error(path.string() + ": cannot write the rawlog");
}

}  // namespace omniloc::replay
