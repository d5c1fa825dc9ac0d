#include <omniloc/data/error.h>
#include <omniloc/fusion/validation.h>

#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "calibration_options.h"
#include "commands.h"

namespace omniloc::apps {
namespace {


// [LABEL=]DIR
fusion::Session loadSession(const std::string& arg) {
  const size_t eq = arg.find('=');
  if (eq == std::string::npos) return fusion::loadSession(arg);
  return fusion::loadSession(arg.substr(eq + 1), arg.substr(0, eq));
}

nlohmann::json toJson(const fusion::SessionScore& s) {
  return {{"session", s.name}, {"runs", s.runs}, {"max_position_error_m", s.max_position_m},
          {"max_heading_error_deg", s.max_heading_deg}, {"mean_ate_rmse_m", s.mean_ate_rmse_m}};
}

}  // namespace

Command addCrossvalCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "crossval",
      "Held-out error of the calibration: leave one recording session out (or, with --by label,\n"
      "one label, e.g. a path type), calibrate on the rest against ground truth, dead-reckon\n"
      "every run of every session from its first ground-truth pose and report the maximum\n"
      "position error per session, train and test side by side (the OptiOdom protocol).\n"
      "SESSION is [LABEL=]DIR, DIR a dataset folder or a folder of them (one session).\n"
      "Example: omniloc crossval square=runs/1205 square=runs/1715 circle=runs/1015 circle=runs/1547");
  auto args = std::make_shared<std::vector<std::string>>();
  auto flags = std::make_shared<CalibrationFlags>();
  auto by = std::make_shared<std::string>("session");
  auto json = std::make_shared<std::string>();
  cmd->add_option("SESSION", *args, "Sessions ([LABEL=]DIR), at least two")->required()->expected(2, -1);
  cmd->add_option("--by", *by, "session: leave one session out; label: leave one label out")
      ->capture_default_str()->check(CLI::IsMember({"session", "label"}));
  cmd->add_option("--json", *json, "Also write the folds (parameters, train and test scores) to FILE");
  addCalibrationFlags(cmd, flags);
  return {cmd, [=]() {
    std::vector<fusion::Session> sessions;
    for (const std::string& a : *args) sessions.push_back(loadSession(a));
    const data::Platform& platform = sessions.front().runs.front().platform;
    for (const fusion::Session& s : sessions)
      for (const data::Dataset& d : s.runs)
        if (d.platform.wheelCount() != platform.wheelCount() || d.platform.half_base_m != platform.half_base_m)
          throw data::InputError((d.folder / "platform.yaml").string(), 0, "",
                                 "differs from " + (sessions.front().runs.front().folder / "platform.yaml").string() +
                                     ": cross-validation needs one platform");
    const fusion::CalibrationOptions options = flags->resolved(true);
    const auto folds = fusion::crossValidate(platform, sessions, options, *by == "label", [](size_t f, size_t n) {
      spdlog::info("fold {}/{}: calibrating ...", f + 1, n);
    });
    fmt::print("{:<28} {:>12} {:>12} {:>12} {:>12}  {}\n", "session", "held out [m]", "all [m]", "nominal [m]",
               "train max [m]", "held-out fold trained on");
    double sum = 0, sum_all = 0;
    size_t count = 0;
    nlohmann::json jf = nlohmann::json::array();
    const fusion::Fold& all = folds.back();
    for (const fusion::Fold& f : folds) {
      double train_max = 0;
      for (const auto& s : f.train_scores) train_max = std::max(train_max, s.max_position_m);
      for (const auto& s : f.test_scores) {
        double in_all = 0;
        for (const auto& a : all.train_scores)
          if (a.name == s.name) in_all = a.max_position_m;
        double nominal = 0;
        for (const fusion::Session& session : sessions)
          if (session.name == s.name) nominal = fusion::scoreSession(session.runs.front().platform, session).max_position_m;
        fmt::print("{:<28} {:>12.4f} {:>12.4f} {:>12.4f} {:>12.4f}  {}\n", s.name, s.max_position_m, in_all, nominal,
                   train_max, fmt::join(f.train, ","));
        sum += s.max_position_m;
        sum_all += in_all;
        ++count;
      }
      for (const std::string& w : f.calibration.warnings)
        spdlog::warn("{}: {}", f.test.empty() ? "all sessions" : "fold without " + fmt::format("{}", fmt::join(f.test, ",")), w);
      nlohmann::json j;
      j["train"] = f.train;
      j["test"] = f.test;
      for (const auto& s : f.train_scores) j["train_scores"].push_back(toJson(s));
      for (const auto& s : f.test_scores) j["test_scores"].push_back(toJson(s));
      j["warnings"] = f.calibration.warnings;
      j["summary"] = fusion::formatSummary(platform, f.calibration);
      jf.push_back(j);
    }
    fmt::print("mean over {} sessions: held out {:.4f} m, calibrated on all {:.4f} m\n", count,
               sum / static_cast<double>(count), sum_all / static_cast<double>(count));
    fmt::print("\ncalibrated on all sessions:\n{}", fusion::formatSummary(platform, all.calibration));
    if (!json->empty()) {
      std::ofstream o(*json);
      if (!o) throw data::InputError(*json, 0, "", "cannot write file");
      o << nlohmann::json{{"by", *by}, {"folds", jf}, {"mean_test_max_position_error_m", sum / static_cast<double>(count)}}.dump(2)
        << "\n";
      if (!o) throw data::InputError(*json, 0, "", "write failed");
    }
    return 0;
  }};
}

}  // namespace omniloc::apps
