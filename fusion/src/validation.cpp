#include <omniloc/fusion/validation.h>

#include <omniloc/data/error.h>
#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::fusion {

CalibrationOptions groundTruthOptions() {
  CalibrationOptions o;
  o.objective = Objective::kTrajectory;
  o.segment_s = 0.1;
  o.estimate_reference_offset = o.estimate_reverse_radii = o.estimate_motion_terms = o.estimate_motion_anisotropy = true;
  o.motion_shape.omega0_rad_s = 0.01;
  o.motion_shape.tau_s = 0.1;
  o.heading_weight = 0.7;
  return o;
}

Session loadSession(const std::filesystem::path& dir, const std::string& label) {
  namespace fs = std::filesystem;
  Session s;
  if (!fs::is_directory(dir)) throw data::InputError(dir.string(), 0, "", "not a directory");
  s.name = dir.has_filename() ? dir.filename().string() : dir.parent_path().filename().string();
  s.label = label.empty() ? s.name : label;
  if (fs::exists(dir / "encoders.csv")) {
    s.runs.push_back(data::loadDataset(dir));
  } else {
    std::vector<fs::path> runs;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_directory() && fs::exists(e.path() / "encoders.csv")) runs.push_back(e.path());
    std::sort(runs.begin(), runs.end());
    if (runs.empty()) throw data::InputError(dir.string(), 0, "", "holds no dataset folder (no */encoders.csv)");
    for (const fs::path& r : runs) s.runs.push_back(data::loadDataset(r));
  }
  for (const data::Dataset& d : s.runs)
    if (!d.groundtruth)
      throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing: held-out scores need ground truth");
  return s;
}

data::EvaluationResult scoreDeadReckoning(const data::Platform& platform, const data::Dataset& d) {
  if (!d.groundtruth) throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing: nothing to score against");
  const data::Trajectory odo = odometry::anchorAt(odometry::deadReckon(platform, d.encoders),
                                                  d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
  return data::evaluate(*d.groundtruth, odo, {data::Alignment::kNone, 0.02, 1.0});
}

SessionScore scoreSession(const data::Platform& platform, const Session& session) {
  SessionScore s;
  s.name = session.name;
  for (const data::Dataset& d : session.runs) {
    const data::EvaluationResult e = scoreDeadReckoning(platform, d);
    s.max_position_m = std::max(s.max_position_m, e.ate_m.max);
    s.max_heading_deg = std::max(s.max_heading_deg, e.heading_deg.max);
    s.mean_ate_rmse_m += e.ate_m.rmse;
    ++s.runs;
  }
  if (s.runs) s.mean_ate_rmse_m /= static_cast<double>(s.runs);
  return s;
}

std::vector<CalibrationRecording> groundTruthRecordings(const std::vector<const data::Dataset*>& runs) {
  std::vector<CalibrationRecording> recs;
  for (const data::Dataset* d : runs) {
    if (!d->groundtruth) throw data::InputError((d->folder / "groundtruth.tum").string(), 0, "", "missing: cannot calibrate against it");
    CalibrationRecording r;
    r.name = d->folder.string();
    r.encoders = &d->encoders;
    r.reference = *d->groundtruth;
    recs.push_back(std::move(r));
  }
  return recs;
}

std::vector<Fold> crossValidate(const data::Platform& platform, const std::vector<Session>& sessions,
                                const CalibrationOptions& options, bool by_label,
                                const std::function<void(size_t, size_t)>& progress) {
  std::vector<std::string> keys;
  for (const Session& s : sessions) {
    const std::string& k = by_label ? s.label : s.name;
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  }
  if (keys.size() < 2)
    throw std::invalid_argument(fmt::format("cross-validation needs at least two {}s, got {}",
                                            by_label ? "label" : "session", keys.size()));
  std::vector<Fold> folds;
  for (size_t f = 0; f <= keys.size(); ++f) {
    if (progress) progress(f, keys.size() + 1);
    Fold fold;
    std::vector<const data::Dataset*> train;
    for (const Session& s : sessions) {
      const bool held = f < keys.size() && (by_label ? s.label : s.name) == keys[f];
      (held ? fold.test : fold.train).push_back(s.name);
      if (!held)
        for (const data::Dataset& d : s.runs) train.push_back(&d);
    }
    fold.calibration = calibrate(platform, groundTruthRecordings(train), options);
    const data::Platform calibrated = data::applyCalibration(platform, fold.calibration.calibration);
    for (const Session& s : sessions) {
      const bool held = std::find(fold.test.begin(), fold.test.end(), s.name) != fold.test.end();
      (held ? fold.test_scores : fold.train_scores).push_back(scoreSession(calibrated, s));
    }
    folds.push_back(std::move(fold));
  }
  return folds;
}

}  // namespace omniloc::fusion
