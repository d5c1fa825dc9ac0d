#include <omniloc/vision/tracker.h>

#include "commands.h"

namespace omniloc::apps {

void addMjpgColourFlag(CLI::App* cmd, bool& colour) {
  cmd->add_flag("--mjpg-colour", colour,
                "MJPG: decode colour frames with FFmpeg and track their brightest channel (coloured LEDs: a red\n"
                "LED's luma is 0.3 of its red). Default: track the JPEG luma, decoded alone (2.3x faster)");
}

void addTrackerFlags(CLI::App* cmd, vision::TrackerOptions& t) {
  const char* group = "LED tracker (vision/tracker.h)";
  cmd->add_option("--track-max-speed", t.max_speed_mps,
                  "Platform speed limit for the tracker's motion-consistency bounds [m/s]")
      ->capture_default_str()->check(CLI::PositiveNumber)->group(group);
  cmd->add_option("--track-max-yaw-rate", t.max_yaw_rate_radps, "Platform yaw-rate limit for the same bounds [rad/s]")
      ->capture_default_str()->check(CLI::PositiveNumber)->group(group);
  cmd->add_option("--track-led-sigma", t.led_model_sigma_m,
                  "LED position / calibration error that the gate allows [m]")
      ->capture_default_str()->check(CLI::PositiveNumber)->group(group);
  cmd->add_option("--track-window", t.window_half_px, "Half size of the window around a predicted LED [px]")
      ->capture_default_str()->check(CLI::Range(2, 200))->group(group);
  cmd->add_option("--track-max-coast", t.max_coast_s, "Track age beyond which it is dropped [s]")
      ->capture_default_str()->check(CLI::PositiveNumber)->group(group);
  cmd->add_option("--track-censor-margin", t.detector.censor_margin_dn,
                  "Pixels within this of full scale count as clipped in the spot fit (\"at least this bright\") [DN, 8-bit scale]")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0))->group(group);
}

}  // namespace omniloc::apps
