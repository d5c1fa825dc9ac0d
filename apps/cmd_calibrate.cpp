#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/error.h>
#include <omniloc/data/metrics.h>
#include <omniloc/fusion/calibration.h>
#include <omniloc/fusion/calibration_policy.h>
#include <omniloc/fusion/validation.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/slip.h>
#include <omniloc/vision/track_video.h>

#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "calibration_options.h"
#include "commands.h"

namespace omniloc::apps {

Command addCalibrateCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate wheel radii, half base and the camera clock offset (Ceres) from one or more\n"
      "recordings of the same platform, with 1-sigma uncertainties. Residuals compare the\n"
      "reference motion between poses about --segment seconds apart with the wheel odometry\n"
      "pre-integrated over the same interval; a Cauchy loss keeps slip from biasing the result.\n"
      "Pose sources: 'camera' (the dataset's video is tracked; camera clock, offset estimated) or\n"
      "'groundtruth' (DATASET/groundtruth.tum, encoder clock); ground truth is only used when\n"
      "asked for. Parameters the recordings cannot determine (no rotation: no half\n"
      "base; a wheel that barely rolls: no radius) are held at nominal with a warning, and\n"
      "written with sigma 0.\n"
      "Example: omniloc calibrate runs/run-01 runs/run-02 --pose-source groundtruth --out calib.yaml");
  auto datasets = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto source = std::make_shared<std::string>("camera");
  auto flags = std::make_shared<CalibrationFlags>();
  auto gt_offset = std::make_shared<bool>(false);
  cmd->add_option("DATASET", *datasets, "Dataset folders (calibrated jointly: one set of radii and half base)")
      ->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output calib.yaml")->required();
  cmd->add_option("--pose-source", *source, "camera | groundtruth")->capture_default_str()
      ->check(CLI::IsMember({"camera", "groundtruth"}));
  addCalibrationFlags(cmd, flags);
  cmd->add_option("--max-time-offset", flags->options.max_time_offset_s, "Search range of the camera clock offset [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--estimate-groundtruth-offset", *gt_offset,
               "Also estimate a clock offset of groundtruth.tum (normally on the encoder clock)");
  auto slip_handling = std::make_shared<std::string>("auto");
  cmd->add_option("--slip", *slip_handling,
                  "exclude: segments overlapping a detected slip interval (slip.h, widened by\n"
                  "--slip-margin) are left out, and the Cauchy loss bounds undetected slip;\n"
                  "keep: only the Cauchy loss (--robust-scale 0 as well: no slip handling at all);\n"
                  "auto: exclude, unless that leaves out more than half of the segments (long\n"
                  "segments on a recording with frequent detections): then keep, with a warning; with\n"
                  "the trajectory objective auto keeps slip in (docs/calibration-cv.md). With --objective\n"
                  "trajectory each excluded interval restarts the dead reckoning at the next reference pose")
      ->capture_default_str()->check(CLI::IsMember({"auto", "exclude", "keep"}));
  auto slip_margin = std::make_shared<double>(0.1);
  cmd->add_option("--slip-margin", *slip_margin, "Widening of each detected slip interval, each side [s]")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  auto validate = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--validate", *validate,
                  "Dataset folders with groundtruth.tum not used for calibrating: their dead-reckoning error\n"
                  "under the nominal and the calibrated parameters is printed as held-out figures")
      ->check(CLI::ExistingDirectory);
  auto tracks_out = std::make_shared<std::string>();
  cmd->add_option("--tracks-out", *tracks_out,
                  "Also write each camera track used (camera clock) to DIR/<dataset folder name>.tum");
  return {cmd, [=]() {
    std::vector<data::Dataset> sets;
    for (const std::string& d : *datasets) sets.push_back(data::loadDataset(d));
    for (size_t k = 1; k < sets.size(); ++k)
      if (sets[k].platform.wheelCount() != sets[0].platform.wheelCount() ||
          sets[k].platform.half_base_m != sets[0].platform.half_base_m)
        throw data::InputError((sets[k].folder / "platform.yaml").string(), 0, "",
                               "differs from " + (sets[0].folder / "platform.yaml").string() +
                                   ": joint calibration needs one platform");
    const fusion::SlipHandling handling = *slip_handling == "exclude" ? fusion::SlipHandling::kExclude
                                          : *slip_handling == "keep"  ? fusion::SlipHandling::kKeep
                                                                      : fusion::SlipHandling::kAuto;
    std::vector<fusion::CalibrationRecording> recs;
    for (const data::Dataset& d : sets) {
      fusion::CalibrationRecording r;
      r.name = d.folder.string();
      r.encoders = &d.encoders;
      if (*source == "groundtruth") {
        if (!d.groundtruth) throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing (--pose-source groundtruth)");
        r.reference = *d.groundtruth;
        r.estimate_time_offset = *gt_offset;
      } else {
        if (!d.video || !d.camera)
          throw data::InputError(d.folder.string(), 0, "",
                                 "no video.* with camera.yaml to track (--pose-source camera); use --pose-source "
                                 "groundtruth to calibrate against groundtruth.tum");
        spdlog::info("tracking {} ...", d.video->string());
        vision::TrackSummary summary;
        r.reference = vision::trackVideo(*d.video, *d.frames, d.folder / "frames.csv", *d.camera,
                                         d.folder / "camera.yaml", d.platform, {}, &summary);
        if (summary.truncated) throw *summary.truncated;  // calibration uses whole recordings only
        spdlog::info("{} frames, {} with a pose", summary.frames, r.reference.size());
        if (!tracks_out->empty()) {
          std::filesystem::create_directories(*tracks_out);
          const std::filesystem::path name = d.folder.has_filename() ? d.folder.filename() : d.folder.parent_path().filename();
          const std::filesystem::path file = std::filesystem::path(*tracks_out) / (name.string() + ".tum");
          data::writeTum(r.reference, file);
          spdlog::info("wrote {}", file.string());
        }
        r.estimate_time_offset = true;
      }
      // --slip auto with the trajectory objective keeps slip in: on the real OptiOdom sessions the
      // detector's false alarms (issue 20) fragment the chains and raise the held-out error
      // (docs/calibration-cv.md); --slip exclude restarts the dead reckoning after each interval.
      const fusion::Objective objective = flags->resolved(*source == "groundtruth").objective;
      if (fusion::excludesSlip(handling, objective, d.platform.wheelCount())) {
        if (d.platform.wheelCount() != 4)
          throw data::InputError((d.folder / "platform.yaml").string(), 0, "",
                                 fmt::format("--slip exclude: slip detection needs 4 wheels, the platform has {}",
                                             d.platform.wheelCount()));
        const odometry::DecodedEncoders decoded = odometry::decodeEncoders(d.encoders, d.platform, {});
        odometry::SlipNoiseModel noise;
        r.excluded = fusion::slipExclusions(odometry::detectSlip(decoded, d.platform, {}, &noise), *slip_margin);
        spdlog::info("{}: {} slip intervals detected; noise model {}", d.folder.string(), r.excluded.size(),
                     odometry::describe(noise));
      }
      recs.push_back(std::move(r));
    }
    const auto opts = std::make_shared<fusion::CalibrationOptions>(flags->resolved(*source == "groundtruth"));
    const fusion::CalibrationResult res =
        fusion::calibrateWithSlipPolicy(sets[0].platform, recs, *opts, handling, [&](size_t intervals) {
          spdlog::warn("--slip auto: excluding the {} detected slip intervals leaves out more than half of the "
                       "{} s segments; slip kept in (bounded only by the robust loss{})",
                       intervals, opts->segment_s, opts->robust_scale > 0 ? "" : ", which is off: --robust-scale 0");
        }).result;
    fmt::print("{}", fusion::formatSummary(sets[0].platform, res));
    // Dead reckoning from the first ground-truth pose, before and after, where there is ground
    // truth: the calibration recordings (in-sample), then the --validate ones (held out).
    const data::Platform calibrated = data::applyCalibration(sets[0].platform, res.calibration);
    std::vector<data::Dataset> held;
    for (const std::string& v : *validate) {
      held.push_back(data::loadDataset(v));
      const data::Dataset& d = held.back();
      if (!d.groundtruth) throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing (--validate scores against it)");
      if (d.platform.wheelCount() != sets[0].platform.wheelCount())
        throw data::InputError((d.folder / "platform.yaml").string(), 0, "", "differs from the calibrated platform's wheel count");
    }
    auto table = [&](const std::vector<data::Dataset>& list, const char* title) {
      bool header = false;
      double worst_before = 0, worst_after = 0;
      for (const data::Dataset& d : list) {
        if (!d.groundtruth) continue;
        if (!header) fmt::print("\n{:<32} max position [m]    max heading [deg]\n", title);
        header = true;
        const data::EvaluationResult before = fusion::scoreDeadReckoning(sets[0].platform, d);
        const data::EvaluationResult after = fusion::scoreDeadReckoning(calibrated, d);
        worst_before = std::max(worst_before, before.ate_m.max);
        worst_after = std::max(worst_after, after.ate_m.max);
        const std::string name = d.folder.has_filename() ? d.folder.filename().string() : d.folder.parent_path().filename().string();
        fmt::print("  {:<30} {:>8.4f} -> {:.4f}  {:>8.3f} -> {:.3f}\n", name, before.ate_m.max, after.ate_m.max,
                   before.heading_deg.max, after.heading_deg.max);
      }
      if (header) fmt::print("  {:<30} {:>8.4f} -> {:.4f}\n", "max", worst_before, worst_after);
    };
    table(sets, "dead reckoning (calibrated on)");
    table(held, "dead reckoning, held out (--validate)");
    for (const std::string& w : res.warnings) spdlog::warn("{}", w);
    const std::filesystem::path path(*out);
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    data::writeCalibration(res.calibration, path);
    fmt::print("wrote {}\n", path.string());
    return 0;
  }};
}

}  // namespace omniloc::apps
