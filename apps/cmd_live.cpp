#include <omniloc/live/live.h>

#include "commands.h"

namespace omniloc::apps {
Command addLiveCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "live",
      "Track the platform live: ceiling camera + encoder stream -> LED tracker + online EKF,\n"
      "shown in a window (keys: space pause the view, r start/stop recording, q/Esc quit) or,\n"
      "with --headless, as TUM pose lines on stdout. --record writes a dataset folder that\n"
      "'omniloc track' and 'omniloc replay' read. Ctrl-C finishes the frame and closes the files.\n"
      "Driving a robot: with --commands, wheel angular-velocity set-points (one line 'seq,t,w1,...,wN' per\n"
      "control step) follow --control PATH on the live estimate (--camera none: odometry only); the robot is\n"
      "stopped (all-zero lines) at the end, on Ctrl-C and on the watchdog (exit 4, cause named).\n"
      "Encoder and command protocols, exit codes: docs/live.md.\n"
      "Example: omniloc live --camera sim:square --encoders sim --duration 5\n"
      "         omniloc live --camera 0 --encoders udp:5005 --platform platform.yaml --camera-model camera.yaml\n"
      "         omniloc live --camera none --encoders udp:5005 --commands udp:192.168.1.20:5006 \\\n"
      "                      --platform platform.yaml --calib calib.yaml --control square:0.5 --headless");
  auto cfg = std::make_shared<live::LiveConfig>();
  auto offset = std::make_shared<double>(0.0);
  cmd->add_option("--camera", cfg->camera, "V4L2 index or /dev/videoN, a video file, sim:SCENARIO, or none (encoders only)")
      ->capture_default_str();
  cmd->add_option("--encoders", cfg->encoders, "serial:/dev/ttyUSB0[:BAUD] | udp:PORT | file:encoders.csv | sim")
      ->capture_default_str();
  cmd->add_option("--platform", cfg->platform_file, "platform.yaml (with led_positions); not with sim:")
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera-model", cfg->camera_file, "camera.yaml of the camera; not with sim:")->check(CLI::ExistingFile);
  cmd->add_option("--calib", cfg->calib_file, "calib.yaml: calibrated radii / half base and camera_time_offset")->check(CLI::ExistingFile);
  CLI::Option* off = cmd->add_option("--time-offset", *offset,
                                     "t_encoder - t_camera [s] (default: --calib, the simulator's, or 0)");
  auto radius = std::make_shared<double>(0.0);
  CLI::Option* rad = cmd->add_option("--radius-sigma", *radius,
                                     "Relative wheel radius noise per encoder sample in the EKF (default 5e-4 with "
                                     "--calib, else 0.03)")
                         ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", cfg->seed, "Simulator seed")->capture_default_str();
  cmd->add_option("--speed", cfg->speed, "Simulator / file playback speed (0 = as fast as processed)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--duration", cfg->duration_s,
                  "Stop after this many camera-clock seconds (--camera none / --commands: encoder-clock) (0 = until the end)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--headless", cfg->headless, "No window: print one TUM pose line per frame on stdout");
  cmd->add_option("--print", cfg->print, "Headless poses: camera (tracker, t_camera + offset) or fused (EKF)")
      ->capture_default_str()
      ->check(CLI::IsMember({"camera", "fused"}));
  cmd->add_option("--record", cfg->record_dir, "Record a dataset folder here (must not hold one already)");
  cmd->add_option("--screenshot", cfg->screenshot, "Write the last frame's overlay to this PNG at the end");
  cmd->add_option("--control", cfg->control,
                  "SCENARIO: drive the simulated platform of SCENARIO in closed loop on the live estimate (with --camera "
                  "sim:SCENARIO --encoders sim). With --commands, the PATH the robot drives from where it stands:\n"
                  "square:SIDE | line:DX,DY | spin:DEG | paper-exp1 | paper-exp2 (metres, world axes)");
  cmd->add_option("--commands", cfg->commands,
                  "Send wheel commands to a robot: udp:HOST:PORT | serial:/dev/ttyUSB0[:BAUD] | file:PATH (dry run)");
  cmd->add_option("--command-log", cfg->command_log, "Write every command line sent to this file");
  cmd->add_option("--command-rate", cfg->command_rate_hz, "Commands per second at most (one per encoder batch) [Hz]")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  cmd->add_option("--watchdog", cfg->watchdog_s,
                  "Stop the robot when no encoder sample has come for this long (and with a camera, when the "
                  "estimate is older) [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--start-timeout", cfg->start_timeout_s,
                  "Give up when no encoder sample (with a camera: no pose) has come this long after the start [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--settle", cfg->settle_s, "Hold the path's end this long before the stop [s]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-speed", cfg->max_speed_mps, "Path speed limit [m/s]")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--max-accel", cfg->max_accel_mps2, "Path acceleration limit [m/s^2]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-position-sigma", cfg->max_position_sigma_m,
                  "With a camera: stop when the fused position sigma exceeds this [m]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  auto start_pose = std::make_shared<std::vector<double>>();
  cmd->add_option("--start-pose", *start_pose, "Pose at the first encoder sample with --camera none: X Y PHI_DEG [m m deg]")
      ->expected(3);
  cmd->add_option("--control-gain", cfg->control_gain_per_s, "Pose feedback gain of --control [1/s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  addTrackerFlags(cmd, cfg->options.tracker);
  addSlipTestFlags(cmd, cfg->options.slip);
  cmd->add_option("--max-bad-lines", cfg->max_consecutive_bad,
                  "Malformed encoder lines in a row that abort the run (single ones are reported and skipped)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  return {cmd, [=]() {
    if (off->count()) cfg->time_offset_s = *offset;
    if (rad->count()) cfg->radius_sigma = *radius;
    if (!start_pose->empty()) cfg->start_pose = {(*start_pose)[0], (*start_pose)[1], (*start_pose)[2]};
    return live::runLive(*cfg, stopOnSignals(false));
  }};
}

}  // namespace omniloc::apps
