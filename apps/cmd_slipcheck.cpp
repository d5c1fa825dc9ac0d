#include <omniloc/data/calibration.h>
#include <omniloc/data/error.h>
#include <omniloc/fusion/validation.h>
#include <omniloc/odometry/slip_reference.h>

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <fmt/os.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {
namespace {

struct RunCheck {
  std::string run;
  odometry::ReferenceSlip reference;
  std::vector<odometry::SlipInterval> slips;
  odometry::SlipNoiseModel noise;
  odometry::SlipDetectionScore score;
};

double percent(size_t a, size_t b) { return b > 0 ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0; }

void printRow(const std::string& name, const std::string& runs, const odometry::SlipDetectionScore& s) {
  fmt::print("{:<38} {:>4} {:>7.1f}s {:>6.2f}% {:>5} {:>4} {:>3.0f}% {:>4} {:>3.0f}% {:>5} {:>5} {:>9} {:>6} {:>6} {:>6.2f}\n",
             name, runs, s.driving_s, s.driving_s > 0 ? 100.0 * s.flagged_s / s.driving_s : 0.0, s.wheel_events,
             s.detected, percent(s.detected, s.wheel_events), s.agreed, percent(s.agreed, s.named), s.body_events,
             s.body_flagged, s.intervals_covered, s.intervals_attributable, s.intervals_agreed,
             s.intervals_covered ? s.sum_p_named / static_cast<double>(s.intervals_covered) : 0.0);
}

nlohmann::json toJson(const odometry::SlipDetectionScore& s) {
  return {{"driving_s", s.driving_s},
          {"flagged_s", s.flagged_s},
          {"flagged_fraction", s.driving_s > 0 ? s.flagged_s / s.driving_s : 0.0},
          {"reference_events", s.events},
          {"single_wheel_events", s.wheel_events},
          {"detected", s.detected},
          {"named", s.named},
          {"agreed", s.agreed},
          {"body_events", s.body_events},
          {"body_events_flagged", s.body_flagged},
          {"intervals_covered", s.intervals_covered},
          {"intervals_attributable", s.intervals_attributable},
          {"intervals_agreed", s.intervals_agreed},
          {"mean_reference_p_of_named_wheel", s.intervals_covered ? s.sum_p_named / static_cast<double>(s.intervals_covered) : 0.0}};
}

}  // namespace

Command addSlipcheckCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "slipcheck",
      "Slip detection checked against motion capture (4-wheel platforms): per run, the slips that\n"
      "groundtruth.tum can see (a wheel's 0.1 s turn off what the measured body motion implies,\n"
      "beyond --threshold-sigma of a robust per-wheel model; the reference clock offset estimated\n"
      "first; odometry/slip_reference.h) against the intervals the slip test detects (the same\n"
      "test as replay, same flags). Each reference event is one wheel's slip or a body deviation\n"
      "(the platform slid as a whole, or the reference erred: along no wheel's redundancy, so no\n"
      "encoder test can see it), whichever explains it better. Prints per session: driving time,\n"
      "the fraction of it flagged, single-wheel events, how many a detected interval overlaps\n"
      "(recall) and in how many the interval names the reference's wheel, and body events (how\n"
      "many flagged). Then per detected interval the reference's own wheel probabilities (one wheel\n"
      "alone slipped, from the deviations over the interval): intervals it covers, attributes with\n"
      "p >= 0.9, and agrees with on the wheel, and its mean probability of the named wheel.\n"
      "SESSION is a dataset folder or a folder of them (what 'omniloc import optiodom' writes).\n"
      "Example: omniloc slipcheck runs/optiodom-omni4-*");
  auto args = std::make_shared<std::vector<std::string>>();
  auto slip = std::make_shared<odometry::SlipOptions>();
  auto ref = std::make_shared<odometry::ReferenceSlipOptions>();
  auto calib = std::make_shared<std::string>();
  auto json = std::make_shared<std::string>();
  auto events = std::make_shared<std::string>();
  cmd->add_option("SESSION", *args, "Sessions (dataset folders or folders of them) with groundtruth.tum")
      ->required()->expected(1, -1);
  cmd->add_option("--calib", *calib, "calib.yaml applied to every run (radii, half base, travel model)")
      ->check(CLI::ExistingFile);
  addSlipFlags(cmd, *slip);
  cmd->add_option("--threshold-sigma", ref->threshold_sigma, "Reference: a visible slip is beyond this many sigma")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--reference-window", ref->window_s, "Reference: window [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--json", *json, "Also write per-run figures and the noise models to FILE");
  cmd->add_option("--events", *events,
                  "Also write the reference events to FILE (CSV: session,run,t_start,t_end,kind (wheel|body),wheel,\n"
                  "z,slip,redundant (n . e) [rad],chi2_wheel,chi2_body,detected,agreed)");
  return {cmd, [=]() {
    std::optional<data::Calibration> cal;
    if (!calib->empty()) cal = data::readCalibration(*calib);
    nlohmann::json jr = nlohmann::json::array();
    std::optional<fmt::ostream> ev;
    if (!events->empty()) {
      ev.emplace(fmt::output_file(*events));
      ev->print("session,run,t_start,t_end,kind,wheel,z,slip,redundant,chi2_wheel,chi2_body,detected,agreed\n");
    }
    fmt::print("{:<38} {:>4} {:>8} {:>7} {:>5} {:>9} {:>9} {:>5} {:>5} {:>9} {:>6} {:>6} {:>6}\n", "session", "runs",
               "driving", "flagged", "wheel", "detected", "agreed", "body", "flagd", "intervals", "attrib", "agreed",
               "p(named)");
    odometry::SlipDetectionScore total;
    for (const std::string& a : *args) {
      const fusion::Session session = fusion::loadSession(a);
      odometry::SlipDetectionScore sum;
      for (const data::Dataset& d : session.runs) {
        if (d.platform.wheelCount() != 4)
          throw data::InputError((d.folder / "platform.yaml").string(), 0, "wheels",
                                 fmt::format("slipcheck needs 4 wheels (the redundant one); this platform has {}",
                                             d.platform.wheelCount()));
        const data::Platform platform = cal ? data::applyCalibration(d.platform, *cal, *calib) : d.platform;
        RunCheck r;
        r.run = d.folder.filename().string();
        const odometry::DecodedEncoders dec = odometry::decodeEncoders(d.encoders, platform);
        r.slips = odometry::detectSlip(dec, platform, *slip, &r.noise);
        try {
          r.reference = odometry::referenceSlip(dec, *d.groundtruth, platform, *ref);
        } catch (const std::invalid_argument& e) {
          throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", e.what());
        }
        r.score = odometry::scoreSlipDetection(r.reference, r.slips);
        odometry::scoreAttribution(r.reference, dec, *d.groundtruth, platform, r.slips, r.score);
        sum += r.score;
        spdlog::debug("{}: slip noise {}", d.folder.string(), odometry::describe(r.noise));
        if (ev)
          for (const odometry::ReferenceSlipEvent& e : r.reference.events) {
            odometry::ReferenceSlip just_e;
            just_e.events = {e};
            const odometry::SlipDetectionScore one = odometry::scoreSlipDetection(just_e, r.slips);
            ev->print("{},{},{:.3f},{:.3f},{},{},{:.2f},{:.5f},{:.5f},{:.1f},{:.1f},{},{}\n", session.name, r.run,
                      e.t_start_s, e.t_end_s, e.single_wheel ? "wheel" : "body", e.wheel + 1, e.z, e.slip_rad,
                      e.redundant_rad, e.chi2_wheel, e.chi2_body, one.detected + one.body_flagged, one.agreed);
          }
        jr.push_back({{"session", session.name},
                      {"run", r.run},
                      {"clock_offset_s", r.reference.clock_offset_s},
                      {"reference_floor_rad", r.reference.floor_rad},
                      {"reference_top_rad", r.reference.top_rad},
                      {"slip_noise", odometry::describe(r.noise)},
                      {"slip_intervals", r.slips.size()},
                      {"score", toJson(r.score)}});
      }
      printRow(session.name, std::to_string(session.runs.size()), sum);
      total += sum;
    }
    printRow("all", "", total);
    if (!json->empty()) {
      std::ofstream f(*json);
      f << nlohmann::json{{"runs", jr}, {"total", toJson(total)}}.dump(2) << "\n";
      if (!f) throw data::InputError(*json, 0, "", "cannot write");
    }
    return 0;
  }};
}

}  // namespace omniloc::apps
