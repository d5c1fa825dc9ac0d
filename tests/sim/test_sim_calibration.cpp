// The `calibration` scenario (issue 6 acceptance recording): four slip events, one per wheel,
// made by low-friction floor patches, and no other slip.
#include <omniloc/sim/simulator.h>

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc::sim {
namespace {

TEST(SimCalibration, FourSlipIntervalsOnePerWheelOnItsPatch) {
  const ScenarioConfig c = makeScenario("calibration", 1);
  ASSERT_EQ(c.plant.friction.patches.size(), 4u);
  // Which wheel stands on which patch, and whether it is slipping there, step by step.
  std::array<std::array<int, kWheels>, kWheels> steps_on{};  // [patch][wheel]
  // A wheel leaving its patch while sliding may take a few steps to grip again.
  int slip_off_patch = 0;
  std::array<double, kWheels> t_left{-1, -1, -1, -1};
  const SimResult r = simulate(c, [&](double t, const Plant& p) {
    for (size_t w = 0; w < kWheels; ++w) {
      const int k = p.patchUnder()[w];
      if (k >= 0) ++steps_on[static_cast<size_t>(k)][w];
      if (k == static_cast<int>(w)) t_left[w] = t;
      if (p.slipping()[w] && k != static_cast<int>(w) && !(t_left[w] >= 0 && t - t_left[w] < 0.01)) ++slip_off_patch;
    }
  });
  EXPECT_NEAR(r.duration_s, 48.0, 1e-9);
  for (size_t k = 0; k < kWheels; ++k)
    for (size_t w = 0; w < kWheels; ++w) {
      if (w == k) EXPECT_GT(steps_on[k][w], 300) << "patch " << k + 1 << " wheel " << w + 1;
      else EXPECT_EQ(steps_on[k][w], 0) << "patch " << k + 1 << " wheel " << w + 1;
    }
  EXPECT_EQ(slip_off_patch, 0);

  test::TempDir dir;
  writeDataset(c, r, dir.path());
  std::ifstream in(dir.path() / "truth.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  const nlohmann::json& slips = truth["slip_intervals"];
  ASSERT_EQ(slips.size(), 4u) << slips.dump();
  std::array<int, kWheels> per_wheel{};
  for (const nlohmann::json& s : slips) {
    const int wheel = s[2].get<int>();
    ASSERT_GE(wheel, 1);
    ASSERT_LE(wheel, 4);
    ++per_wheel[static_cast<size_t>(wheel - 1)];
    EXPECT_GT(s[1].get<double>() - s[0].get<double>(), 0.2) << "wheel " << wheel;
  }
  for (int n : per_wheel) EXPECT_EQ(n, 1);
  EXPECT_EQ(truth["friction_patches"].size(), 4u);
  for (const nlohmann::json& s : slips)
    std::printf("[sim] calibration: wheel %d slips %.3f-%.3f s\n", s[2].get<int>(), s[0].get<double>(), s[1].get<double>());
}

}  // namespace
}  // namespace omniloc::sim
