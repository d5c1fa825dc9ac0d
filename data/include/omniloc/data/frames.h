#pragma once
// `frames.csv`: header `frame,t`; video frame index (file order, strictly increasing; a gap
// is a dropped frame) and capture time t [s] on the camera clock, strictly increasing.
// t_encoder = t_camera + camera_time_offset.

#include <cstdint>
#include <filesystem>
#include <vector>

namespace omniloc::data {

struct FrameLog {
  std::vector<int64_t> frame;
  std::vector<double> t_camera_s;
  size_t size() const { return frame.size(); }
};

FrameLog readFrames(const std::filesystem::path& path);

// Rows k (0-based; file line k + 2) where t advances by more than `factor` times the median
// frame period times the frame-index step: a camera clock that jumps forward (docs/robustness.md).
// Needs at least 3 frames; a dropped frame (index gap) is not a jump.
std::vector<size_t> frameClockJumps(const FrameLog& frames, double factor = 2.0);
void writeFrames(const FrameLog& frames, const std::filesystem::path& path);

}  // namespace omniloc::data
