// Held-out calibration on the real OptiOdom sessions (data/examples/, imported by the
// optiodom_sessions fixture): leave one recording session out over the four omni4 sessions,
// train on one and test on the other for omni3, against OptiOdom's figures (OPTIODOM.md) and
// against plain least squares on radii and half base (the peer's objective) run here.
// Figures measured on 2026-12-18 (docs/calibration-cv.md); bounds about 10 % above them.

#include <omniloc/fusion/validation.h>

#include <omniloc/data/calibration.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <numeric>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc::fusion {
namespace {

const std::string kDir = OMNILOC_OPTIODOM_DIR;
const std::vector<std::string> kOmni4 = {"optiodom-omni4-square", "optiodom-omni4-square-080920201715",
                                         "optiodom-omni4-circular-080920201015", "optiodom-omni4-circular-080920201547"};
// OPTIODOM.md: OptiOdom ('irprop-') trained on the other three sessions, and on all four.
constexpr double kOptiOdomHeldOut[4] = {0.1184, 0.1085, 0.0916, 0.0452};
constexpr double kOptiOdomJoint[4] = {0.1166, 0.1053, 0.0686, 0.0474};

std::vector<Session> load(const std::vector<std::string>& names) {
  std::vector<Session> s;
  for (const std::string& n : names) s.push_back(loadSession(kDir + "/" + n));
  return s;
}

// Plain least squares on radii and half base, positions only: the objective OptiOdom minimises.
CalibrationOptions peerOptions() {
  CalibrationOptions o;
  o.objective = Objective::kTrajectory;
  o.segment_s = 0.1;
  o.estimate_roller_angle = false;
  o.heading_weight = 0;
  return o;
}

struct Scores {
  std::vector<double> held_out, joint;  // per session, in the order given
};

Scores run(const std::vector<Session>& sessions, const CalibrationOptions& o) {
  const std::vector<Fold> folds = crossValidate(sessions.front().runs.front().platform, sessions, o, false);
  Scores s;
  for (const Session& session : sessions) {
    for (const Fold& f : folds)
      for (const SessionScore& t : f.test_scores)
        if (t.name == session.name) s.held_out.push_back(t.max_position_m);
    for (const SessionScore& t : folds.back().train_scores)
      if (t.name == session.name) s.joint.push_back(t.max_position_m);
  }
  return s;
}

double mean(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()); }

void print(const std::string& what, const std::vector<Session>& sessions, const Scores& s) {
  for (size_t i = 0; i < sessions.size(); ++i)
    std::cout << "[ figure ] " << what << " " << sessions[i].name << ": held out " << s.held_out[i] << " m, trained on all "
              << s.joint[i] << " m\n";
}

// One test per robot (ctest runs each test in its own process): the folds run once.
TEST(RealCrossValidation, Omni4LeaveOneSessionOutAndJoint) {
  const std::vector<Session> sessions = load(kOmni4);
  const Scores s = run(sessions, groundTruthOptions());
  print("omni4 omniloc", sessions, s);
  const double held_out[4] = {0.0455, 0.0606, 0.0496, 0.0450}, joint[4] = {0.0441, 0.0554, 0.0286, 0.0339};
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(kOmni4[i]);
    EXPECT_LT(s.held_out[i], 1.1 * held_out[i]);
    // Below OptiOdom on every split; on 1547, the fast circles, by 0.2 mm (0.0450 against 0.0452).
    EXPECT_LT(s.held_out[i], kOptiOdomHeldOut[i]);
    EXPECT_LT(s.joint[i], 1.1 * joint[i]);
    EXPECT_LE(s.joint[i], 0.8 * kOptiOdomJoint[i]);
  }
  const double ratio = mean(s.held_out) / (std::accumulate(kOptiOdomHeldOut, kOptiOdomHeldOut + 4, 0.0) / 4);
  std::cout << "[ figure ] omni4 held-out mean " << mean(s.held_out) << " m, " << ratio << " x OptiOdom's\n";
  EXPECT_LT(ratio, 0.6);  // measured 0.552; acceptance 0.8
}

// The peer's objective, run here, lands within 3 % of OptiOdom's own held-out figures (Rprop on
// the same objective; trained on all four within 7 %), so the comparison above is with the
// method as published.
TEST(RealCrossValidation, Omni4PeerReproducesOptiOdom) {
  const std::vector<Session> sessions = load(kOmni4);
  const Scores peer = run(sessions, peerOptions());
  print("omni4 peer", sessions, peer);
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(kOmni4[i]);
    EXPECT_NEAR(peer.held_out[i] / kOptiOdomHeldOut[i], 1.0, 0.03);
    EXPECT_NEAR(peer.joint[i] / kOptiOdomJoint[i], 1.0, 0.08);
  }
}

// omni3: two sessions (square, circular); trained on one, tested on the other.
TEST(RealCrossValidationOmni3, TrainOnOneSessionTestOnTheOther) {
  const std::vector<Session> sessions = load({"optiodom-omni3-square-221220201934", "optiodom-omni3-circular-221220201701"});
  const Scores peer = run(sessions, peerOptions());
  const Scores ours = run(sessions, groundTruthOptions());
  print("omni3 peer", sessions, peer);
  print("omni3 omniloc", sessions, ours);
  const double measured[2] = {0.1941, 0.1850}, measured_peer[2] = {0.2819, 0.2136};
  for (size_t i = 0; i < 2; ++i) {
    SCOPED_TRACE(sessions[i].name);
    EXPECT_NEAR(peer.held_out[i], measured_peer[i], 0.01);
    EXPECT_LT(ours.held_out[i], 1.1 * measured[i]);
    EXPECT_LT(ours.held_out[i], peer.held_out[i]);
  }
  EXPECT_LT(mean(ours.held_out), 0.8 * mean(peer.held_out));  // measured 0.765
  // Trained on both: 0.1039 and 0.0584 m (peer 0.2122 and 0.1296).
  EXPECT_LT(ours.joint[0], 1.1 * 0.1039);
  EXPECT_LT(ours.joint[1], 1.1 * 0.0584);
}

// omni3 through the command line: `import optiodom` (the fixture), `calibrate` on the square
// session, `replay` of a held-out circular run with that calib.yaml. The replay's odometry is the
// library's dead reckoning under the calibrated travel model (same figure to 1e-9 m); a
// three-wheel platform has no redundant wheel, which replay says instead of writing slip.csv.
TEST(RealCrossValidationOmni3, CalibrateAndReplayEndToEnd) {
  const std::string bin = OMNILOC_BINARY;
  const test::TempDir dir;
  const std::string square = kDir + "/optiodom-omni3-square-221220201934";
  const std::string run = kDir + "/optiodom-omni3-circular-221220201701/run-01";
  const std::string calib = (dir.path() / "calib.yaml").string(), out = (dir.path() / "replay").string();
  const std::string log = (dir.path() / "log.txt").string();
  ASSERT_EQ(std::system((bin + " calibrate " + square + "/run-* --pose-source groundtruth --out " + calib + " > " + log + " 2>&1").c_str()), 0);
  ASSERT_EQ(std::system((bin + " replay " + run + " --calib " + calib + " --out " + out + " >> " + log + " 2>&1").c_str()), 0);
  std::stringstream text;
  text << std::ifstream(log).rdbuf();
  EXPECT_NE(text.str().find("slip detection needs 4 wheels; platform has 3"), std::string::npos) << text.str();
  EXPECT_FALSE(std::filesystem::exists(out + "/slip.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/report.html"));
  const nlohmann::json m = nlohmann::json::parse(std::ifstream(out + "/metrics.json"));
  const double replayed = m["trajectories"]["odometry"]["none"]["max_position_error_m"].get<double>();
  const data::Dataset d = data::loadDataset(run);
  const double library = scoreDeadReckoning(data::applyCalibration(d.platform, data::readCalibration(calib)), d).ate_m.max;
  std::cout << "[ figure ] omni3 calibrated on the square session, circular run 1 replayed: max position error " << replayed
            << " m (nominal 0.2936 m)\n";
  EXPECT_NEAR(replayed, library, 1e-9);
  EXPECT_LT(replayed, 1.1 * 0.0470);
}

}  // namespace
}  // namespace omniloc::fusion
