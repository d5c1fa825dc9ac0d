#pragma once
// Importer for the OptiOdom data set (Sousa et al., J. Intell. Robot. Syst. 2022): per-run CSV
// without header, `t, x_gt, y_gt, theta_gt, odo_1..odo_N` at any cycle rate, odo_i wheel i's
// encoder ticks in that cycle; metadata CSV with rows `key,v1,v2,...` (type omni4 | omni3;
// ngear, encRes: wheel travel per cycle is pi D_i odo_i / (ngear encRes); Li [m]; Di: wheel
// diameters [m]).
// omni4 (ngear = encRes = 1: odo_i in wheel revolutions, whole multiples of 1/11520 rev): the
// authors' model maps onto the general layout as wheels at (+-L1/2, +-L2/2) with 45-degree
// rollers: wheel travel rows [1,-1,-k], [-1,-1,-k], [1,1,-k], [-1,1,-k], k = (L1+L2)/2.
// omni3 (integer ticks, ngear encRes ticks per wheel revolution): three omni wheels at
// distance L, rows [-sqrt(3)/2, -1/2, -L], [sqrt(3)/2, -1/2, -L], [0, 1, -L]: wheels at
// L (1/2, -sqrt(3)/2), L (1/2, sqrt(3)/2) and (-L, 0), each driving along its row's (x, y).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <filesystem>
#include <vector>

namespace omniloc::data {

inline constexpr int kOptiOdomCountsPerRev = 11520;

struct OptiOdomMetadata {
  std::string type;           // omni4 | omni3
  std::vector<double> L_m;    // omni4: L1, L2; omni3: L
  std::vector<double> D_m;    // wheel diameters (4 or 3)
  double ngear = 1, enc_res = 1;  // ticks per wheel revolution = ngear * encRes

  int wheelCount() const { return type == "omni3" ? 3 : 4; }
  // Encoder counts per file unit: omni4 files hold revolutions (11520 counts each), omni3 ticks.
  double countsPerUnit() const { return ngear * enc_res == 1 ? kOptiOdomCountsPerRev : 1.0; }
};

struct OptiOdomRun {
  EncoderLog encoders;        // cumulative counts, round(odo * counts_per_unit) per cycle
  Trajectory groundtruth;     // same clock as the encoders
};

OptiOdomMetadata readOptiOdomMetadata(const std::filesystem::path& path);
// Checks that every odo_i * counts_per_unit lies within 2e-5 counts of a whole count and rejects
// the file if not.
OptiOdomRun readOptiOdomRun(const std::filesystem::path& path, int wheel_count,
                            double counts_per_unit = kOptiOdomCountsPerRev);
Platform optiOdomPlatform(const OptiOdomMetadata& meta);

// Writes DIR/run-01, DIR/run-02, ... (platform.yaml, encoders.csv, groundtruth.tum) and
// returns their paths.
std::vector<std::filesystem::path> importOptiOdom(const std::vector<std::filesystem::path>& runs,
                                                  const std::filesystem::path& metadata,
                                                  const std::filesystem::path& out_dir);

}  // namespace omniloc::data
