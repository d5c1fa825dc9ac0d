#pragma once
// report.html: one self-contained page (no network) summarising a replay: notes, metrics,
// plots drawn by gnuplot (a generated script, SVG embedded as data URIs), the calibration
// table with sigmas and one video frame with the detected LEDs (PNG data URI).
// Plots: trajectories over the floor (camera, odometry, fused, ground truth); position and
// heading error over time against groundtruth.tum; per wheel the redundant-wheel residual
// e_i = n_i * S (S summed over the slip window, slip.h) with the detected intervals shaded.
// Without gnuplot on PATH the page is written without the plots and says so.

#include <omniloc/replay/replay.h>

#include <filesystem>
#include <string>

namespace omniloc::replay {

// Writes the page to `path` (gnuplot's working files go to a temporary folder, removed after).
void writeReport(const ReplayResult& result, const std::filesystem::path& path);

// RFC 4648 base64 of `bytes`.
std::string base64(const std::string& bytes);

// gnuplot executable used by writeReport: $OMNILOC_GNUPLOT if set, else "gnuplot".
std::string gnuplotCommand();

}  // namespace omniloc::replay
