#pragma once
// Held-out evaluation of a calibration: dead reckoning of recordings with ground truth
// (motion capture, groundtruth.tum on the encoder clock) from each recording's first pose,
// scored by the maximum position error over a session's runs (the OptiOdom protocol), and
// leave-one-out cross-validation over recording sessions or over labels (e.g. path type).

#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/fusion/calibration.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace omniloc::fusion {

// One sitting of the robot: its runs, and a label that groups sessions (path type, day).
struct Session {
  std::string name;    // e.g. the folder name
  std::string label;   // the name when no label is given
  std::vector<data::Dataset> runs;
};

// The calibration options chosen by cross-validation over the OptiOdom sessions of both robots
// (docs/calibration-cv.md) for a motion-capture reference: the trajectory objective with poses
// 0.1 s apart, heading residuals at weight 0.7, and every wheel-travel term (omega0 0.01 rad/s,
// average over 0.1 s).
CalibrationOptions groundTruthOptions();

// A session folder: DIR is a dataset folder, or holds dataset folders (what `omniloc import
// optiodom` writes); every run needs groundtruth.tum. Throws data::InputError naming the folder.
Session loadSession(const std::filesystem::path& dir, const std::string& label = "");

// Dead reckoning of `d` under `platform` anchored at its first ground-truth pose, scored
// against the ground truth without alignment. Throws data::InputError without groundtruth.tum.
data::EvaluationResult scoreDeadReckoning(const data::Platform& platform, const data::Dataset& d);

struct SessionScore {
  std::string name;
  double max_position_m = 0;  // over all runs of the session
  double max_heading_deg = 0;
  double mean_ate_rmse_m = 0; // mean over runs
  size_t runs = 0;
};
SessionScore scoreSession(const data::Platform& platform, const Session& session);

// Reference recordings for calibrate() from ground truth (encoder clock, no offset). The
// trajectory objective integrates through slip: no intervals are excluded.
std::vector<CalibrationRecording> groundTruthRecordings(const std::vector<const data::Dataset*>& runs);

struct Fold {
  std::vector<std::string> train, test;  // session names
  CalibrationResult calibration;
  std::vector<SessionScore> train_scores, test_scores;
};

// Leave one session out (by_label = false) or one label out: calibrate on the rest, score every
// session; then, as the last fold (test empty), calibrate on all sessions (in-sample scores).
// `progress` (may be empty) is called before each fold with its index and count.
std::vector<Fold> crossValidate(const data::Platform& platform, const std::vector<Session>& sessions,
                                const CalibrationOptions& options, bool by_label,
                                const std::function<void(size_t, size_t)>& progress = {});

}  // namespace omniloc::fusion
