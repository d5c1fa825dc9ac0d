#pragma once
// `omniloc replay`: one recording (dataset folder, docs/dataset.md) end to end.
//
// Stages: track the video (camera clock), calibrate (wheel radii, half base and the camera
// clock offset, fusion/calibration.h) against the camera track when asked or when no
// calibration is given and there is a video, dead-reckon the encoders with slip detection
// (odometry/odometry.h), fuse odometry and camera (fusion/smoother.h), score every trajectory
// against groundtruth.tum (data/metrics.h) and write the report (report.h).
// Clocks: every trajectory written is on the encoder clock; camera poses are moved there with
// the offset of the calibration in use (t_encoder = t_camera + camera_time_offset). Without a
// calibrated offset and with a video, replay estimates the offset alone (radii and half base
// held) so that camera.tum is never on the camera clock.
// Outputs (OUT/): odometry.tum, odometry_cov.csv, glitches.csv, slip.csv (4 wheels), and with a
// video camera.tum, fused.tum; calib.yaml (the parameters in use, when calibrated or given);
// metrics.json (always; scores when there is a groundtruth.tum); report.html. Formats:
// docs/replay.md.
// Failures: what the recording was expected to give and did not (a video with no pose, a camera
// clock offset that cannot be estimated, a trajectory that cannot be scored against the ground
// truth). Replay still writes every output it can, lists them in ReplayResult::failures, in
// metrics.json and in the report; the app exits non-zero unless --allow-fallback.

#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/fusion/calibration.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/replay/slip_camera.h>
#include <omniloc/vision/track_video.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace omniloc::replay {

enum class CalibrateMode {
  kAuto,    // calibrate when no calibration file is given and the recording has a video
  kAlways,  // calibrate (against the camera track, or groundtruth.tum without a video)
  kNever,
};

struct ReplayOptions {
  std::filesystem::path dataset;
  std::filesystem::path out;
  std::filesystem::path calib_file;          // empty: nominal platform.yaml
  CalibrateMode calibrate = CalibrateMode::kAuto;
  bool robust = false;                        // apply glitch rules, exclude slipping wheels
  bool lenient_time = false;                  // accept non-increasing encoder times (dropped)
  std::optional<mrpt::math::TPose2D> initial_pose;  // at the first encoder sample
  odometry::OdometryOptions odometry;         // decode / slip options (report_only etc. set from robust)
  fusion::CalibrationOptions calibration;
  double camera_sigma_xy_m = 3e-4, camera_sigma_phi_rad = 3e-4;  // fused.tum camera noise
  bool fuse_groundtruth = false;              // testing only: fuse groundtruth.tum as the camera
  bool report = true;                         // write report.html
  bool rawlog = false;                        // OUT/replay.rawlog + OUT/replay_Images/ (rawlog.h)
  bool exports = true;                        // NAME_kitti.txt, NAME_times.txt, NAME_euroc.csv of each trajectory
  // With a video: name each slipping wheel from the camera twist (slip_camera.h), combined with
  // the encoder time history; false: time history alone (slip.h).
  bool camera_slip_wheels = true;
  // Progress bar with rate and time left on stderr while tracking (the app turns it on when
  // stderr is a terminal and --quiet is not given).
  bool progress = false;
  // Set (e.g. by a SIGINT handler) to stop early: tracking ends after the current frame, the
  // encoders are cut at the last tracked frame and the remaining (fast) stages run on what was
  // processed; ReplayResult::interrupted says so. nullptr: not interruptible.
  const std::atomic<bool>* stop = nullptr;
  // Video decoders (vision/video_reader.h): 0 one per hardware thread (intra-only codecs), 1 one.
  int decoders = 0;
  // MJPG tracked on its JPEG luma (VideoReaderOptions::mjpg_luma); false: colour, brightest channel.
  bool mjpg_luma = true;
  vision::TrackerOptions tracker;  // the LED tracker's options (vision/tracker.h)
  // Failures (see above) become warnings: nominal parameters, offset 0 or no scores are accepted.
  bool allow_fallback = false;
};

// Time of each stage [s]: load (reading the dataset), video (wall time of decoding and tracking,
// which run in parallel threads: decode_s is summed over the decoder threads, track_s is the
// tracker's), calibrate, odometry, fusion, outputs (files and scores), wall (the whole run
// without report.html).
struct StageTimes {
  double load_s = 0, video_s = 0, decode_s = 0, track_s = 0, calibrate_s = 0, odometry_s = 0, fusion_s = 0,
         outputs_s = 0, wall_s = 0;
};

struct ReplayResult {
  data::Dataset dataset;
  data::Platform platform;                    // in use (calibrated when there is a calibration)
  std::optional<data::Calibration> calibration;  // in use, as written to calib.yaml
  std::optional<fusion::CalibrationResult> calibration_run;  // when replay calibrated
  std::string calibration_source;             // "calib.yaml FILE", "camera", "groundtruth", "nominal"
  double time_offset_s = 0;                   // applied to the camera track
  odometry::OdometryResult odometry;          // trajectory relative to its first pose
  data::Trajectory odometry_world;            // odometry.tum (anchored)
  std::optional<vision::TrackSummary> track;  // per frame results
  std::pair<size_t, cv::Mat> report_frame{0, cv::Mat()};  // frame shown in the report (index, image)
  std::optional<data::Trajectory> camera;     // camera.tum (encoder clock)
  std::optional<data::Trajectory> fused;      // fused.tum
  std::vector<odometry::SlipInterval> history_slips;  // wheels named by the time history alone
  std::optional<CameraSlipStats> camera_slip;  // when the camera named the wheels
  // metrics[name][alignment]: "camera" / "odometry" / "fused" against groundtruth.tum, with
  // alignment "none" and "se2"; computed from the files as written.
  std::map<std::string, std::map<std::string, data::EvaluationResult>> metrics;
  data::EvaluateOptions metric_options;       // max_diff_s, delta_s used
  std::vector<std::string> notes;             // what replay decided, for the report
  std::vector<std::string> failures;          // see above; empty when everything expected was done
  bool interrupted = false;                   // stopped early (ReplayOptions::stop)
  double interrupted_at_s = 0;                // encoder-clock end of what was processed (interrupted or truncated video)
  StageTimes times;                           // decode_s: summed over the decoder threads
  std::string decoding;                       // how the video was decoded (VideoReader::describe)
  std::vector<std::filesystem::path> written;
};

// The dataset's video through vision::trackVideo (decoding threads, tracker and options as
// `video`; its stop and on_frame are set here), poses on the camera clock; summary.decoding
// says how it was decoded. Stops after the current frame when *stop becomes true
// (summary.frames says how far it got). progress: a bar on stderr.
// report_frame (optional): a copy of the first frame at or after the middle of the video with all
// three LEDs tracked, and its index in frames.csv order (for the report, without decoding twice).
// save_frames_dir (optional): every frame the tracker sees also written there as
// frame_NNNNNN.png (the frame index of frames.csv).
data::Trajectory trackVideoPipelined(const data::Dataset& dataset, vision::TrackSummary& summary,
                                     const std::atomic<bool>* stop = nullptr, bool progress = false,
                                     const std::filesystem::path* save_frames_dir = nullptr,
                                     std::pair<size_t, cv::Mat>* report_frame = nullptr,
                                     vision::TrackVideoOptions video = {});

// Runs every stage and writes the outputs. Throws data::InputError for bad input files and
// std::invalid_argument for unusable options.
ReplayResult runReplay(const ReplayOptions& options);

// Exports of a trajectory for other tools (encoder clock):
// KITTI odometry poses: one line per pose, the 3x4 matrix [R | t] row-major (R = Rz(phi),
// t = (x, y, 0)), and beside it the times [s], one per line (KITTI's times.txt).
void writeKitti(const data::Trajectory& trajectory, const std::filesystem::path& poses,
                const std::filesystem::path& times);
// EuRoC-style CSV: header "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],
// q_RS_y [],q_RS_z []", time in integer nanoseconds.
void writeEurocCsv(const data::Trajectory& trajectory, const std::filesystem::path& path);

// metrics.json: the run's summary (frames, slips, calibration, stage times, notes, failures) and
// {"reference": groundtruth.tum or null, "trajectories": {name: {alignment: <omniloc evaluate --json>}}}
// (docs/replay.md).
void writeMetricsJson(const ReplayResult& result, const std::filesystem::path& path, bool fallback_allowed = false);

}  // namespace omniloc::replay
