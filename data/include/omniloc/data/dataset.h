#pragma once
// A dataset folder (docs/dataset.md): platform.yaml and encoders.csv are required;
// frames.csv, camera.yaml, video.* and groundtruth.tum are optional.

#include <omniloc/data/camera.h>
#include <omniloc/data/encoders.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <filesystem>
#include <optional>

namespace omniloc::data {

struct Dataset {
  std::filesystem::path folder;
  Platform platform;
  EncoderLog encoders;
  std::optional<FrameLog> frames;
  std::optional<CameraModel> camera;
  std::optional<std::filesystem::path> video;  // first file named video.*
  std::optional<Trajectory> groundtruth;
};

// Loads and cross-checks the folder (wheel count of encoders.csv against platform.yaml,
// video without frames.csv); throws InputError naming the offending file.
Dataset loadDataset(const std::filesystem::path& folder, const EncoderReadOptions& encoder_options = {});

}  // namespace omniloc::data
