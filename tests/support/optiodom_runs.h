#pragma once
// The bundled real OptiOdom runs 1-4 imported into dataset folders, and the SOURCE.md scoring:
// dead reckoning anchored at the first ground-truth pose, no alignment.

#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/odometry/integrator.h>

#include <filesystem>
#include <string>
#include <vector>

#include "support/temp_dir.h"

namespace omniloc::test {

inline std::vector<std::filesystem::path> importOptiOdomRuns(const std::filesystem::path& out_dir) {
  std::vector<std::filesystem::path> runs;
  for (int i = 1; i <= 4; ++i) runs.push_back(optiodomDir() / ("080920201205_run-0" + std::to_string(i) + ".csv"));
  return data::importOptiOdom(runs, optiodomDir() / "080920201205_metadata.csv", out_dir);
}

inline data::EvaluationResult scoreDeadReckoning(const data::Dataset& d, const data::Trajectory& odometry,
                                                 data::Alignment alignment = data::Alignment::kNone) {
  const data::Trajectory anchored =
      odometry::anchorAt(odometry, d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
  return data::evaluate(*d.groundtruth, anchored, {alignment, 0.02, 1.0});
}

}  // namespace omniloc::test
