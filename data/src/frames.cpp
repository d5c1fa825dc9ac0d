#include <omniloc/data/frames.h>

#include <omniloc/data/error.h>

#include <algorithm>

#include <fmt/format.h>
#include <fmt/os.h>

#include "csv.h"

namespace omniloc::data {

FrameLog readFrames(const std::filesystem::path& path) {
  detail::LineReader reader(path);
  std::string_view line;
  if (!reader.next(line)) reader.fail("header", "empty file (expected header frame,t)");
  if (line != "frame,t") reader.fail("header", fmt::format("expected \"frame,t\", got \"{}\"", line));
  FrameLog log;
  while (reader.next(line)) {
    if (line.empty()) reader.fail("", "empty line");
    std::vector<std::string_view> f = detail::splitFields(line, ',');
    if (f.size() != 2) reader.fail("", fmt::format("expected 2 columns, got {}", f.size()));
    const int64_t frame = reader.parseInt(f[0], "frame");
    const double t = reader.parseDouble(f[1], "t");
    if (frame < 0) reader.fail("frame", "negative frame index");
    if (!log.frame.empty() && frame <= log.frame.back())
      reader.fail("frame", fmt::format("frame index does not increase ({} after {})", frame, log.frame.back()));
    if (!log.t_camera_s.empty() && !(t > log.t_camera_s.back()))
      reader.fail("t", fmt::format("time does not increase ({} after {})", t, log.t_camera_s.back()));
    log.frame.push_back(frame);
    log.t_camera_s.push_back(t);
  }
  if (log.frame.empty()) reader.fail("", "no frames after the header");
  return log;
}

std::vector<size_t> frameClockJumps(const FrameLog& frames, double factor) {
  std::vector<size_t> jumps;
  if (frames.size() < 3) return jumps;
  std::vector<double> period;  // per frame-index step
  for (size_t k = 1; k < frames.size(); ++k)
    period.push_back((frames.t_camera_s[k] - frames.t_camera_s[k - 1]) /
                     static_cast<double>(frames.frame[k] - frames.frame[k - 1]));
  std::vector<double> sorted = period;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (size_t k = 1; k < frames.size(); ++k)
    if (period[k - 1] > factor * median) jumps.push_back(k);
  return jumps;
}

void writeFrames(const FrameLog& frames, const std::filesystem::path& path) {
  auto out = fmt::output_file(path.string());
  out.print("frame,t\n");
  for (size_t k = 0; k < frames.size(); ++k) out.print("{},{:.6f}\n", frames.frame[k], frames.t_camera_s[k]);
}

}  // namespace omniloc::data
