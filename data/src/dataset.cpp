#include <omniloc/data/dataset.h>

#include <omniloc/data/error.h>

#include <fmt/format.h>

namespace omniloc::data {

Dataset loadDataset(const std::filesystem::path& folder, const EncoderReadOptions& encoder_options) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(folder)) throw InputError(folder.string(), 0, "", "not a dataset folder");
  Dataset d;
  d.folder = folder;
  d.platform = readPlatform(folder / "platform.yaml");
  d.encoders = readEncoders(folder / "encoders.csv", encoder_options);
  if (d.encoders.wheel_count != d.platform.wheelCount())
    throw InputError((folder / "encoders.csv").string(), 1, "header",
                     fmt::format("{} encoder columns but platform.yaml describes {} wheels",
                                 d.encoders.wheel_count, d.platform.wheelCount()));
  if (fs::exists(folder / "frames.csv")) d.frames = readFrames(folder / "frames.csv");
  if (fs::exists(folder / "camera.yaml")) d.camera = readCamera(folder / "camera.yaml");
  if (fs::exists(folder / "groundtruth.tum")) {
    d.groundtruth = readTum(folder / "groundtruth.tum");
    if (d.groundtruth->empty())
      throw InputError((folder / "groundtruth.tum").string(), 0, "", "no poses");
  }
  for (const fs::directory_entry& e : fs::directory_iterator(folder))
    if (e.is_regular_file() && e.path().stem() == "video") {
      d.video = e.path();
      break;
    }
  if (d.video && !d.frames)
    throw InputError(d.video->string(), 0, "", "video without frames.csv (frame capture times)");
  return d;
}

}  // namespace omniloc::data
