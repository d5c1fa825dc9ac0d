#include <omniloc/replay/replay.h>

#include <atomic>
#include <cmath>
#include <filesystem>

#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <map>

#include "commands.h"

namespace omniloc::apps {
namespace {

mrpt::math::TPose2D parsePose(const std::string& text) {
  double v[3];
  size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t comma = text.find(',', pos);
    const std::string part = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    size_t used = 0;
    try {
      v[i] = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size() || !std::isfinite(v[i]) || (i < 2) != (comma != std::string::npos))
      throw std::invalid_argument(fmt::format("--initial-pose: expected x,y,phi (m, m, rad), got \"{}\"", text));
    pos = comma + 1;
  }
  return mrpt::math::TPose2D(v[0], v[1], v[2]);
}

}  // namespace

Command addReplayCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Process a recorded dataset folder end to end (docs/replay.md): track the video, calibrate,\n"
      "dead-reckon the wheel encoders with slip detection, fuse, score and report. Written to OUT/:\n"
      "  odometry.tum: one pose per encoder sample (encoder clock), starting at --initial-pose if\n"
      "    given, else at the first camera pose, else at the first ground-truth pose, else at the origin.\n"
      "  slip.csv t_start,t_end,wheel,peak,confidence (4-wheel platforms): intervals where the\n"
      "    redundant wheel residual e = dtheta - J J^+ dtheta fails a chi-square test over --slip-window\n"
      "    (noise: --slip-noise nominal, quantisation q^2/6 plus --radius-tolerance; or learned,\n"
      "    fitted on the recording: a bias per wheel and direction and the noise as a function of\n"
      "    speed, robust to the slips, over quantisation; or auto, the default: nominal unless the\n"
      "    learned model predicts that the nominal test false-alarms at over ten times the stated\n"
      "    rate, as on real robots; the model used is in the report; threshold set by\n"
      "    --false-alarms-per-hour); peak is the largest |e| [rad]. wheel (1-based) and confidence:\n"
      "    with a video, the wheel whose turn over the interval (+-0.1 s) disagrees with J times the\n"
      "    camera's body motion, confidence = its probability P(h | camera) among the 4 hypotheses\n"
      "    'only wheel h slipped' (Gaussian camera noise --camera-sigma at both ends, quantisation,\n"
      "    radius uncertainty; slip amount integrated out; uniform prior; replay/slip_camera.h).\n"
      "    Without camera poses at both ends (or no video): the wheel whose exclusion leaves the\n"
      "    smoothest body twist, confidence = its share of R_i^(-0.39 m/2), R_i the leave-one-out\n"
      "    roughness (odometry/slip.h; the temperature 0.39 calibrates it on simulated slips: among\n"
      "    intervals given confidence p a fraction p is named right). 1 = clear, 0.25 = cannot tell.\n"
      "  odometry_cov.csv t,xx,xy,xphi,yy,yphi,phiphi: first-order pose covariance\n"
      "    [m^2, m rad, rad^2] from quantisation and radius tolerance, relative to the first pose.\n"
      "  glitches.csv sample,last_sample,kind,wheel,detail: decoding glitches (time going\n"
      "    back or repeating: sample dropped; jump above --max-wheel-rate; counter stuck while\n"
      "    the others move by more than --stuck-counts).\n"
      "  camera.tum (with a video): the LED track (as 'omniloc track'), on the encoder clock.\n"
      "  fused.tum (with a video): odometry and camera smoothed at the encoder rate (fusion/smoother.h).\n"
      "  calib.yaml: the calibration in use (estimated or --calib), when there is one.\n"
      "  metrics.json: frames posed, slips, calibration, stage times, notes and failures; with a\n"
      "    groundtruth.tum also 'omniloc evaluate --json' figures of each trajectory, alignments none and se2.\n"
      "  report.html: one self-contained page with plots (gnuplot), tables and a video frame.\n"
      "  NAME_kitti.txt + NAME_times.txt (KITTI poses, 3x4 rows), NAME_euroc.csv (EuRoC-style,\n"
      "    ns timestamps) of camera, odometry and fused (--no-exports skips them).\n"
      "Calibration: --calibrate estimates wheel radii, half base and the camera clock offset\n"
      "(Ceres, as 'omniloc calibrate') against the camera track, or against groundtruth.tum when\n"
      "there is no video. Without --calib, a recording with a video is calibrated automatically\n"
      "(--no-calibrate: nominal parameters). A --calib without camera_time_offset gets the offset\n"
      "estimated alone, so camera.tum is always on the encoder clock.\n"
      "Without --robust, odometry.tum is plain least squares and glitches and slips are only\n"
      "reported; with --robust, jumps and stuck runs are excluded and inside slip intervals whose\n"
      "wheel confidence reaches --exclude-min-confidence the twist is re-fitted from the other three\n"
      "wheels (elsewhere plain least squares), with the covariance inflated.\n"
      "Example: omniloc replay runs/run-01 --out out/run-01 --robust");
  auto dataset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto calib = std::make_shared<std::string>();
  auto initial = std::make_shared<std::string>();
  cmd->add_option("DATASET", *dataset, "Dataset folder (docs/dataset.md)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output folder (created if needed)")->required();
  cmd->add_option("--calib", *calib, "calib.yaml with wheel_radii and half_base")->check(CLI::ExistingFile);
  auto calibrate = std::make_shared<bool>(false);
  auto no_calibrate = std::make_shared<bool>(false);
  auto no_report = std::make_shared<bool>(false);
  cmd->add_flag("--calibrate", *calibrate, "Calibrate (see above), starting from --calib if given");
  cmd->add_flag("--no-calibrate", *no_calibrate, "Never calibrate (nominal or --calib parameters)")->excludes("--calibrate");
  cmd->add_flag("--no-report", *no_report, "Skip report.html");
  auto quiet = std::make_shared<bool>(false);
  cmd->add_flag("--quiet", *quiet, "No progress bar (it is only drawn when stderr is a terminal)");
  auto rawlog = std::make_shared<bool>(false);
  cmd->add_flag("--rawlog", *rawlog,
                "Also write OUT/replay.rawlog (MRPT: CObservationOdometry per encoder sample, CObservationImage per\n"
                "frame with its PNG in OUT/replay_Images/; slow: every frame is written as PNG)");
  auto no_exports = std::make_shared<bool>(false);
  cmd->add_flag("--no-exports", *no_exports, "Skip the KITTI and EuRoC exports");
  auto history_wheels = std::make_shared<bool>(false);
  cmd->add_flag("--slip-wheel-from-history", *history_wheels,
                "Name slipping wheels from the encoder time history even with a video");
  cmd->add_option("--initial-pose", *initial, "Start pose x,y,phi [m, m, rad] at the first encoder sample");
  auto opt = std::make_shared<odometry::OdometryOptions>();
  auto robust = std::make_shared<bool>(false);
  auto lenient = std::make_shared<bool>(false);
  auto fuse_gt = std::make_shared<bool>(false);
  // Default: about the tracker's measured error on the simulator's 3 m ceiling camera (0.36 mm ATE).
  auto cam_sigma = std::make_shared<std::pair<double, double>>(0.0003, 0.0003);
  cmd->add_flag("--robust", *robust, "Apply the glitch rules and exclude slipping wheels (see above)");
  cmd->add_flag("--lenient-time", *lenient,
                "Accept encoders.csv rows whose t does not increase (reported in glitches.csv, dropped)");
  addSlipFlags(cmd, opt->slip);
  auto tracker = std::make_shared<vision::TrackerOptions>();
  addTrackerFlags(cmd, *tracker);
  cmd->add_option("--exclude-min-confidence", opt->exclude_min_confidence,
                  "With --robust: exclude a slipping wheel only when its confidence reaches this (else plain\n"
                  "least squares inside the interval; 0 = every interval). The default was chosen on two\n"
                  "simulators: never worse than plain least squares on either (docs/slip-real.md)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  static const std::map<std::string, odometry::OdometryOptions::SlipRefit> refits{
      {"named", odometry::OdometryOptions::SlipRefit::kNamedWheel},
      {"mean", odometry::OdometryOptions::SlipRefit::kPosteriorMean}};
  cmd->add_option("--slip-refit", opt->slip_refit,
                  "With --robust, the motion inside a slip interval: named = the fit to the other wheels of the\n"
                  "named wheel; mean = the mean of those fits over the wheel posterior (slip.csv's probabilities;\n"
                  "a sure name gives the named fit, an even posterior plain least squares)")
      ->transform(CLI::CheckedTransformer(refits).description(""))
      ->type_name("named|mean")
      ->default_str("named");
  cmd->add_option("--max-wheel-rate", opt->decode.max_wheel_rate_rad_s, "Faster wheel increments are jumps [rad/s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--stuck-counts", opt->decode.stuck_min_counts,
                  "A counter unchanged while the others turn it by more counts is stuck")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--fuse-groundtruth", *fuse_gt,
                "Testing only: write OUT/fused.tum fusing groundtruth.tum instead of the camera track");
  auto decoders = std::make_shared<int>(0);
  cmd->add_option("--decoders", *decoders,
                  "Video decoding threads: 0 one per hardware thread for intra-only codecs (FFV1: chunks of\n"
                  "frames decoded in parallel; MJPG: frame k by decoder k mod N; handed to the tracker in order,\n"
                  "the same poses as one decoder); 1 one decoder. Other codecs always get one (the report says\n"
                  "which was used)")
      ->capture_default_str()->check(CLI::Range(0, 64));
  auto mjpg_colour = std::make_shared<bool>(false);
  addMjpgColourFlag(cmd, *mjpg_colour);
  auto allow_fallback = std::make_shared<bool>(false);
  cmd->add_flag("--allow-fallback", *allow_fallback,
                "Exit 0 when replay cannot do what the recording was expected to give (a video with no pose, a\n"
                "camera clock offset that cannot be estimated, a trajectory that cannot be scored): by default it\n"
                "still writes every output it can, lists the failures in metrics.json and the report, and exits 3");
  cmd->add_option("--camera-sigma", *cam_sigma, "Camera pose noise for fused.tum: xy [m] phi [rad]")
      ->capture_default_str();
  return {cmd, [=]() {
    replay::ReplayOptions ro;
    ro.dataset = *dataset;
    ro.out = *out;
    ro.calib_file = *calib;
    ro.calibrate = *calibrate ? replay::CalibrateMode::kAlways
                   : *no_calibrate ? replay::CalibrateMode::kNever : replay::CalibrateMode::kAuto;
    ro.robust = *robust;
    ro.lenient_time = *lenient;
    if (!initial->empty()) ro.initial_pose = parsePose(*initial);
    ro.odometry = *opt;
    ro.camera_sigma_xy_m = cam_sigma->first;
    ro.camera_sigma_phi_rad = cam_sigma->second;
    ro.fuse_groundtruth = *fuse_gt;
    ro.report = !*no_report;
    ro.camera_slip_wheels = !*history_wheels;
    ro.exports = !*no_exports;
    ro.rawlog = *rawlog;
    ro.allow_fallback = *allow_fallback;
    ro.decoders = *decoders;
    ro.mjpg_luma = !*mjpg_colour;
    ro.tracker = *tracker;
    ro.progress = !*quiet && isatty(STDERR_FILENO);
    ro.stop = &stopOnSignals(true);  // first Ctrl-C: write what was processed; a second one kills
    const replay::ReplayResult r = replay::runReplay(ro);
    for (const std::filesystem::path& p : r.written) fmt::print("wrote {}\n", p.string());
    for (const char* name : {"camera", "fused", "odometry"}) {
      auto it = r.metrics.find(name);
      if (it == r.metrics.end() || !it->second.count("none")) continue;
      const data::EvaluationResult& e = it->second.at("none");
      fmt::print("{:<9} vs groundtruth (align none): ATE rmse {:.4f} mm, max {:.4f} mm; heading rmse {:.4f} deg\n", name,
                 1e3 * e.ate_m.rmse, 1e3 * e.ate_m.max, e.heading_deg.rmse);
    }
    if (!r.odometry.covariance.empty()) {
      const Eigen::Matrix3d& P = r.odometry.covariance.back();
      fmt::print("final pose sigma: x {:.4f} m, y {:.4f} m, phi {:.3f} deg; {} glitches\n", std::sqrt(P(0, 0)),
                 std::sqrt(P(1, 1)), std::sqrt(P(2, 2)) * 180.0 / M_PI, r.odometry.decoded.glitches.size());
    }
    if (ro.report) fmt::print("report: {}\n", (std::filesystem::path(*out) / "report.html").string());
    const replay::StageTimes& t = r.times;
    const double span = r.dataset.encoders.t_encoder_s.back() - r.dataset.encoders.t_encoder_s.front();
    fmt::print("time: {:.2f} s in all ({:.1f}x real time); loading {:.2f} s, {}calibration {:.2f} s, odometry {:.2f} s, "
               "fusion {:.2f} s, outputs {:.2f} s\n",
               t.wall_s, t.wall_s > 0 ? span / t.wall_s : 0.0, t.load_s,
               r.track ? fmt::format("video {:.2f} s (decoding {:.2f} s summed over {}; tracking {:.2f} s beside it), ",
                                     t.video_s, t.decode_s, r.decoding, t.track_s)
                       : std::string(),
               t.calibrate_s, t.odometry_s, t.fusion_s, t.outputs_s);
    if (r.track && r.track->truncated) {
      fmt::print(stderr, "omniloc: error: {}; the files in {} are complete and cover t <= {:.3f} s (encoder clock)\n",
                 r.track->truncated->what(), *out, r.interrupted_at_s);
      return 2;
    }
    if (r.interrupted) {
      fmt::print(stderr, "omniloc: interrupted: the files in {} are complete and cover t <= {:.3f} s (encoder clock)\n",
                 *out, r.interrupted_at_s);
      return 130;
    }
    if (!r.failures.empty() && !ro.allow_fallback) {
      fmt::print(stderr,
                 "omniloc: error: replay could not do {} thing(s) expected of this recording (listed above, in "
                 "{}/metrics.json and the report); the outputs written are complete. --allow-fallback accepts them\n",
                 r.failures.size(), *out);
      return 3;
    }
    return 0;
  }};
}

}  // namespace omniloc::apps
