// `omniloc batch`: eight simulated recordings, one of them corrupted; the other seven complete,
// the broken one reported in the summary, exit 1; the same outputs and summary with -j 1, -j 2
// and GNU parallel running one recording per job (docs/batch.md). Speed: bench_replay.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

namespace fs = std::filesystem;

using test::slurp;

int run(const std::string& cmd, const fs::path& log) {
  const int rc = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::vector<std::vector<std::string>> csvRows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      else if (c == ',' && !quoted) cells.push_back(cell), cell.clear();
      else cell += c;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

// The summary without the columns that depend on when and where it ran (wall_s, dataset path).
std::vector<std::vector<std::string>> comparable(std::vector<std::vector<std::string>> rows) {
  for (auto& r : rows) {
    if (r.size() < 16) continue;
    r.erase(r.begin() + 13, r.begin() + 15);
  }
  return rows;
}

TEST(Batch, BrokenRecordingReportedOthersCompleteAnyEngine) {
  test::TempDir dir;
  const std::string bin = OMNILOC_BINARY;
  const fs::path recs = dir.path() / "recs";
  for (int i = 1; i <= 8; ++i)
    ASSERT_EQ(run(fmt::format("{} sim --scenario square --seed {} --duration 8 --no-video --out {}", bin, i,
                              (recs / fmt::format("rec-{}", i)).string()),
                  dir.path() / "sim.log"),
              0)
        << slurp(dir.path() / "sim.log");
  std::ofstream(recs / "rec-3" / "encoders.csv", std::ios::app) << "8.5,garbage\n";

  const fs::path manifest = dir.path() / "manifest.txt";
  {
    std::ofstream m(manifest);
    m << "# one dataset per line\n";
    for (int i = 1; i <= 8; ++i) m << (recs / fmt::format("rec-{}", i)).string() << "\n";
  }
  const fs::path o1 = dir.path() / "j1", o2 = dir.path() / "j2";
  EXPECT_EQ(run(fmt::format("{} batch --manifest {} --out {} -j 1 --replay-flags=--robust", bin, manifest.string(),
                            o1.string()),
                dir.path() / "j1.log"),
            1)
      << slurp(dir.path() / "j1.log");
  EXPECT_EQ(run(fmt::format("{} batch {} --out {} -j 2 --replay-flags=--robust", bin, recs.string(), o2.string()),
                dir.path() / "j2.log"),
            1)
      << slurp(dir.path() / "j2.log");
  const std::string log = slurp(dir.path() / "j2.log");
  EXPECT_NE(log.find("8 recordings in"), std::string::npos) << log;
  EXPECT_NE(log.find("7 ok, 1 failed"), std::string::npos) << log;
  EXPECT_NE(log.find("rec-3: failed (exit 2) (") , std::string::npos) << log;
  EXPECT_NE(log.find("s): omniloc: error: " + (recs / "rec-3" / "encoders.csv").string() + ":"),
            std::string::npos)
      << log;

  const auto rows = csvRows(o2 / "summary.csv");
  ASSERT_EQ(rows.size(), 9u);
  EXPECT_EQ(rows[0][0], "recording");
  EXPECT_EQ(rows[0][15], "error");
  for (size_t k = 1; k < rows.size(); ++k) {
    SCOPED_TRACE(rows[k][0]);
    ASSERT_EQ(rows[k].size(), 16u);
    if (rows[k][0] == "rec-3") {
      EXPECT_EQ(rows[k][1], "failed (exit 2)");
      EXPECT_NE(rows[k][15].find("encoders.csv:"), std::string::npos) << rows[k][15];
      continue;
    }
    EXPECT_EQ(rows[k][1], "ok");
    EXPECT_EQ(rows[k][3], "8.000");  // duration
    EXPECT_EQ(rows[k][4], "");       // no video: no frames, no camera or fused scores
    EXPECT_EQ(rows[k][7], "nominal");
    EXPECT_GT(std::stod(rows[k][9]), 1e-3);  // nominal odometry against ground truth: millimetres
    EXPECT_LT(std::stod(rows[k][9]), 0.05);
    EXPECT_EQ(rows[k][12], "");
    for (const char* f : {"odometry.tum", "slip.csv", "metrics.json", "report.html", "replay.log", "status.json"})
      EXPECT_TRUE(fs::exists(o2 / rows[k][0] / f)) << f;
  }
  EXPECT_NE(slurp(o2 / "summary.html").find("<a href=\"rec-1/report.html\">rec-1</a>"), std::string::npos);
  EXPECT_EQ(comparable(csvRows(o1 / "summary.csv")), comparable(rows));

  // GNU parallel over the manifest, one recording per job, then the summary from the folder alone.
  ASSERT_EQ(std::system("command -v parallel > /dev/null"), 0) << "GNU parallel (Debian 'parallel', install-deps.sh)";
  const fs::path o3 = dir.path() / "parallel";
  run(fmt::format("grep -v '^#' {} | parallel --will-cite -j 2 {} batch {{}} --out {} --no-summary --replay-flags=--robust",
                  manifest.string(), bin, o3.string()),
      dir.path() / "parallel.log");
  EXPECT_EQ(run(fmt::format("{} batch --summarize --out {}", bin, o3.string()), dir.path() / "sum.log"), 1)
      << slurp(dir.path() / "sum.log");
  EXPECT_EQ(comparable(csvRows(o3 / "summary.csv")), comparable(rows));
  // A manifest line that is not a folder: the file and line named.
  std::ofstream(manifest, std::ios::app) << "/no/such/recording\n";
  EXPECT_EQ(run(fmt::format("{} batch --manifest {} --out {}", bin, manifest.string(), (dir.path() / "bad").string()),
                dir.path() / "bad.log"),
            2);
  EXPECT_NE(slurp(dir.path() / "bad.log").find(manifest.string() + ":10: /no/such/recording: no such folder"),
            std::string::npos)
      << slurp(dir.path() / "bad.log");
}

}  // namespace
}  // namespace omniloc
