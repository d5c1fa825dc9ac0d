#pragma once
// Importer for the OptiOdom data set (Sousa et al., J. Intell. Robot. Syst. 2022): per-run CSV
// without header, `t, x_gt, y_gt, theta_gt, w1..wN` at 100 Hz, w_i the wheel rotation in
// that cycle [rev]; metadata CSV with rows `key,v1,v2,...` (Li: L1, L2 [m]; Di: wheel
// diameters [m]).
// The authors' omni4 model maps onto the general layout as wheels at (+-L1/2, +-L2/2) with
// 45-degree rollers: wheel travel rows [1,-1,-k], [-1,-1,-k], [1,1,-k], [-1,1,-k], k = (L1+L2)/2.

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <filesystem>
#include <vector>

namespace omniloc::data {

inline constexpr int kOptiOdomCountsPerRev = 11520;

struct OptiOdomMetadata {
  std::string type;
  std::vector<double> L_m;    // L1, L2
  std::vector<double> D_m;    // wheel diameters
};

struct OptiOdomRun {
  EncoderLog encoders;        // cumulative counts, round(w * 11520) per cycle
  Trajectory groundtruth;     // same clock as the encoders
};

OptiOdomMetadata readOptiOdomMetadata(const std::filesystem::path& path);
// Checks that every w lies within 2e-5 counts of a whole count and rejects the file if not.
OptiOdomRun readOptiOdomRun(const std::filesystem::path& path, int wheel_count);
Platform optiOdomPlatform(const OptiOdomMetadata& meta);

// Writes DIR/run-01, DIR/run-02, ... (platform.yaml, encoders.csv, groundtruth.tum) and
// returns their paths.
std::vector<std::filesystem::path> importOptiOdom(const std::vector<std::filesystem::path>& runs,
                                                  const std::filesystem::path& metadata,
                                                  const std::filesystem::path& out_dir);

}  // namespace omniloc::data
