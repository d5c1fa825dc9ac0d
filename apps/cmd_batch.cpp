// `omniloc batch`: many recordings through `omniloc replay`, one child process each (a crash or
// a bad file stops that recording only), up to -j at once; OUT/NAME/ holds each replay's outputs,
// replay.log and status.json; OUT/summary.csv and OUT/summary.html one row per recording. The
// summary is built from those files alone (--summarize), so any engine that runs
// `omniloc batch DATASET --out OUT --no-summary` per recording (GNU parallel, a Slurm array)
// gives the same outputs and summary (docs/batch.md).
#include <omniloc/data/error.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <thread>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"

extern char** environ;

namespace omniloc::apps {
namespace {

namespace fs = std::filesystem;

bool isDataset(const fs::path& p) { return fs::is_regular_file(p / "encoders.csv"); }

// Dataset folders of the arguments: a dataset, or a folder of datasets (its subfolders that are).
std::vector<fs::path> datasets(const std::vector<std::string>& args, const std::string& manifest) {
  std::vector<std::string> all = args;
  if (!manifest.empty()) {
    std::ifstream in(manifest);
    if (!in) throw data::InputError(manifest, 0, "", "cannot read the manifest");
    int line_no = 0;
    for (std::string line; std::getline(in, line);) {
      ++line_no;
      line.erase(0, line.find_first_not_of(" \t"));
      line.erase(line.find_last_not_of(" \t\r") + 1);
      if (line.empty() || line[0] == '#') continue;
      if (!fs::is_directory(line)) throw data::InputError(manifest, line_no, "", fmt::format("{}: no such folder", line));
      all.push_back(line);
    }
  }
  std::vector<fs::path> out;
  for (const std::string& a : all) {
    if (isDataset(a)) {
      out.emplace_back(a);
      continue;
    }
    std::vector<fs::path> inside;
    for (const fs::directory_entry& e : fs::directory_iterator(a))
      if (e.is_directory() && isDataset(e.path())) inside.push_back(e.path());
    if (inside.empty())
      throw data::InputError(a, 0, "", "neither a dataset folder (no encoders.csv) nor a folder of dataset folders");
    std::sort(inside.begin(), inside.end());
    out.insert(out.end(), inside.begin(), inside.end());
  }
  return out;
}

// Output folder names: the dataset folder's name, with its parent's name before it where two
// recordings share a name (run-01 of two sessions).
std::vector<std::string> outputNames(const std::vector<fs::path>& sets) {
  std::map<std::string, int> count;
  for (const fs::path& d : sets) ++count[fs::weakly_canonical(d).filename().string()];
  std::vector<std::string> names;
  for (const fs::path& d : sets) {
    const fs::path c = fs::weakly_canonical(d);
    const std::string n = c.filename().string();
    names.push_back(count[n] > 1 ? c.parent_path().filename().string() + "_" + n : n);
  }
  return names;
}

std::vector<std::string> splitWords(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

std::string lastErrorLine(const fs::path& log) {
  std::ifstream in(log);
  std::string last, line;
  while (std::getline(in, line))
    if (line.find("error") != std::string::npos) last = line;
  return last;
}

void writeStatus(const fs::path& dir, const fs::path& dataset, int exit_code, double wall_s) {
  nlohmann::json j = {{"dataset", dataset.string()}, {"exit_code", exit_code}, {"wall_s", wall_s},
                      {"error", exit_code == 0 ? std::string() : lastErrorLine(dir / "replay.log")}};
  std::ofstream(dir / "status.json") << j.dump(2) << "\n";
}

// One row of the summary from OUT/NAME/status.json and metrics.json.
struct Row {
  std::string name, dataset, status, error, calibration;
  int exit_code = -1;
  double wall_s = 0, duration_s = 0, offset_s = 0;
  long frames = -1, posed = -1, slips = -1;
  std::map<std::string, double> ate;  // trajectory -> rmse [m] (align none)
  double odometry_max_m = -1;
  bool report = false;
};

Row readRow(const fs::path& dir) {
  Row r;
  r.name = dir.filename().string();
  const fs::path status = dir / "status.json";
  if (!fs::exists(status)) {
    r.status = "not run";
    return r;
  }
  const nlohmann::json s = nlohmann::json::parse(std::ifstream(status));
  r.dataset = s.value("dataset", "");
  r.exit_code = s.value("exit_code", -1);
  r.wall_s = s.value("wall_s", 0.0);
  r.error = s.value("error", "");
  r.status = r.exit_code == 0 ? "ok" : r.exit_code == 3 ? "failures (exit 3)" : fmt::format("failed (exit {})", r.exit_code);
  r.report = fs::exists(dir / "report.html");
  const fs::path metrics = dir / "metrics.json";
  if (!fs::exists(metrics)) return r;
  const nlohmann::json m = nlohmann::json::parse(std::ifstream(metrics));
  r.duration_s = m["encoders"].value("duration_s", 0.0);
  if (!m["frames"].is_null()) r.frames = m["frames"].value("processed", 0L), r.posed = m["frames"].value("posed", 0L);
  r.slips = m["slips"].value("intervals", 0L);
  r.calibration = m["calibration"].value("source", "");
  r.offset_s = m.value("camera_time_offset_s", 0.0);
  for (const auto& [name, by] : m["trajectories"].items())
    if (by.contains("none")) r.ate[name] = by["none"]["ate_m"]["rmse"].get<double>();
  if (m["trajectories"].contains("odometry"))
    r.odometry_max_m = m["trajectories"]["odometry"]["none"]["ate_m"]["max"].get<double>();
  if (r.exit_code == 3 && !m["failures"].empty()) r.error = m["failures"][0].get<std::string>();
  return r;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string htmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  return o;
}

// OUT/summary.csv and OUT/summary.html from the OUT/NAME/ folders; returns the rows.
std::vector<Row> summarize(const fs::path& out) {
  std::vector<Row> rows;
  std::vector<fs::path> dirs;
  for (const fs::directory_entry& e : fs::directory_iterator(out))
    if (e.is_directory() && fs::exists(e.path() / "status.json")) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& d : dirs) rows.push_back(readRow(d));
  const auto num = [](double v, const char* f) { return v < 0 ? std::string() : fmt::format(fmt::runtime(f), v); };
  const auto cnt = [](long v) { return v < 0 ? std::string() : std::to_string(v); };
  const auto ate = [&](const Row& r, const char* n) { return r.ate.count(n) ? num(r.ate.at(n), "{:.6f}") : std::string(); };
  {
    std::ofstream csv(out / "summary.csv.tmp");
    csv << "recording,status,exit_code,duration_s,frames,frames_posed,slips,calibration,camera_time_offset_s,"
           "odometry_ate_rmse_m,odometry_max_m,camera_ate_rmse_m,fused_ate_rmse_m,wall_s,dataset,error\n";
    for (const Row& r : rows)
      csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", csvField(r.name), csvField(r.status),
                         r.exit_code, num(r.duration_s, "{:.3f}"), cnt(r.frames), cnt(r.posed), cnt(r.slips),
                         csvField(r.calibration), num(r.offset_s, "{:.6f}"), ate(r, "odometry"),
                         num(r.odometry_max_m, "{:.6f}"), ate(r, "camera"), ate(r, "fused"), num(r.wall_s, "{:.2f}"),
                         csvField(r.dataset), csvField(r.error));
  }
  fs::rename(out / "summary.csv.tmp", out / "summary.csv");
  size_t ok = 0;
  for (const Row& r : rows) ok += r.exit_code == 0;
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>omniloc batch</title>\n"
                  "<style>body{font-family:Helvetica,Arial,sans-serif;margin:1.5em;color:#222}table{border-collapse:"
                  "collapse;font-size:0.9em}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:"
                  "#f2f2f2}td:first-child,td.l{text-align:left}tr.bad td{background:#fde8e8}</style></head><body>\n";
  h += fmt::format("<h1>omniloc batch: {}</h1>\n<p>{} recordings, {} ok, {} not.</p>\n", htmlEscape(out.string()),
                   rows.size(), ok, rows.size() - ok);
  h += "<table><tr><th>recording</th><th>status</th><th>duration [s]</th><th>frames posed</th><th>slips</th>"
       "<th>calibration</th><th>odometry ATE [mm]</th><th>odometry max [mm]</th><th>camera ATE [mm]</th>"
       "<th>fused ATE [mm]</th><th>time [s]</th><th>error</th></tr>\n";
  const auto mm = [](const Row& r, const char* n) { return r.ate.count(n) ? fmt::format("{:.3f}", 1e3 * r.ate.at(n)) : ""; };
  for (const Row& r : rows)
    h += fmt::format("<tr{}><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td>"
                     "<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2f}</td><td class=\"l\">{}</td></tr>\n",
                     r.exit_code == 0 ? "" : " class=\"bad\"",
                     r.report ? fmt::format("<a href=\"{0}/report.html\">{0}</a>", htmlEscape(r.name)) : htmlEscape(r.name),
                     htmlEscape(r.status), num(r.duration_s, "{:.1f}"),
                     r.frames < 0 ? std::string() : fmt::format("{} / {}", r.posed, r.frames), cnt(r.slips),
                     htmlEscape(r.calibration), mm(r, "odometry"),
                     r.odometry_max_m < 0 ? std::string() : fmt::format("{:.1f}", 1e3 * r.odometry_max_m), mm(r, "camera"),
                     mm(r, "fused"), r.wall_s, htmlEscape(r.error));
  h += "</table>\n<p>Columns: docs/batch.md. Per recording: NAME/report.html, NAME/metrics.json, NAME/replay.log.</p>"
       "\n</body></html>\n";
  std::ofstream(out / "summary.html.tmp") << h;
  fs::rename(out / "summary.html.tmp", out / "summary.html");
  return rows;
}

struct Child {
  pid_t pid;
  size_t index;
  std::chrono::steady_clock::time_point start;
};

}  // namespace

Command addBatchCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Replay many recordings (docs/batch.md): each DATASET (a dataset folder, or a folder of\n"
      "dataset folders) goes through 'omniloc replay DATASET --out OUT/NAME --quiet' plus\n"
      "--replay-flags, in its own process, up to -j at once (each with hardware threads / j video\n"
      "decoders unless --replay-flags has --decoders). OUT/NAME/ gets the replay's outputs,\n"
      "replay.log and status.json; OUT/summary.csv and OUT/summary.html one row per recording\n"
      "(status, duration, frames posed, slips, calibration, ATE against groundtruth.tum where there\n"
      "is one, time). A recording that fails is reported in its row and the others go on; the exit\n"
      "status is then 1. --summarize rebuilds the summary from OUT/ alone, after recordings were\n"
      "run elsewhere (GNU parallel, Slurm: 'omniloc batch DATASET --out OUT --no-summary' each).\n"
      "Example: omniloc batch runs/optiodom-omni4-square-080920201205 --out out/1205 -j 2 --replay-flags=--robust");
  auto args = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto jobs = std::make_shared<int>(0);
  auto flags = std::make_shared<std::string>();
  auto manifest = std::make_shared<std::string>();
  auto summarize_only = std::make_shared<bool>(false);
  auto no_summary = std::make_shared<bool>(false);
  cmd->add_option("DATASET", *args, "Dataset folders, or folders of dataset folders")->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output folder: OUT/NAME/ per recording, OUT/summary.csv, OUT/summary.html")->required();
  cmd->add_option("-j,--jobs", *jobs, "Recordings replayed at once (0: one per hardware thread)")
      ->capture_default_str()->check(CLI::Range(0, 256));
  cmd->add_option("--replay-flags", *flags, "Flags for each 'omniloc replay', e.g. \"--robust --calibrate\"");
  cmd->add_option("--manifest", *manifest, "File with one dataset folder per line (# comments)")->check(CLI::ExistingFile);
  cmd->add_flag("--summarize", *summarize_only, "Only rebuild OUT/summary.csv and OUT/summary.html from OUT/*/")
      ->excludes("--replay-flags");
  cmd->add_flag("--no-summary", *no_summary, "Do not write the summary (each engine job runs one recording)")
      ->excludes("--summarize");
  return {cmd, [=]() {
    const fs::path o = *out;
    if (*summarize_only) {
      if (!fs::is_directory(o)) throw data::InputError(o.string(), 0, "", "no such folder");
      const std::vector<Row> rows = summarize(o);
      fmt::print("wrote {} and {} ({} recordings)\n", (o / "summary.csv").string(), (o / "summary.html").string(),
                 rows.size());
      return std::all_of(rows.begin(), rows.end(), [](const Row& r) { return r.exit_code == 0; }) ? 0 : 1;
    }
    const std::vector<fs::path> sets = datasets(*args, *manifest);
    if (sets.empty()) throw std::invalid_argument("no DATASET and no --manifest: nothing to replay");
    const std::vector<std::string> names = outputNames(sets);
    fs::create_directories(o);
    const std::string self = fs::read_symlink("/proc/self/exe").string();
    const std::vector<std::string> extra = splitWords(*flags);
    const size_t j = *jobs > 0 ? static_cast<size_t>(*jobs) : std::max(1u, std::thread::hardware_concurrency());
    // The cores shared out: each replay decodes with hardware threads / j decoders (at least one).
    const bool user_decoders = std::any_of(extra.begin(), extra.end(), [](const std::string& f) {
      return f.rfind("--decoders", 0) == 0;
    });
    const size_t decoders = std::max<size_t>(1, std::max(1u, std::thread::hardware_concurrency()) / j);
    std::atomic<bool>& stop = stopOnSignals(true);
    std::vector<Child> running;
    size_t next = 0, done = 0, failed = 0;
    const auto t0 = std::chrono::steady_clock::now();
    while ((next < sets.size() && !stop) || !running.empty()) {
      while (next < sets.size() && running.size() < j && !stop) {
        const fs::path dir = o / names[next];
        fs::create_directories(dir);
        fs::remove(dir / "status.json");
        std::vector<std::string> argv = {self, "replay", sets[next].string(), "--out", dir.string(), "--quiet"};
        argv.insert(argv.end(), extra.begin(), extra.end());
        if (!user_decoders) argv.insert(argv.end(), {"--decoders", std::to_string(decoders)});
        std::vector<char*> cargv;
        for (std::string& a : argv) cargv.push_back(a.data());
        cargv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        const std::string log = (dir / "replay.log").string();
        posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_adddup2(&fa, 1, 2);
        pid_t pid = 0;
        const int rc = posix_spawn(&pid, self.c_str(), &fa, nullptr, cargv.data(), environ);
        posix_spawn_file_actions_destroy(&fa);
        if (rc != 0) throw std::runtime_error(fmt::format("cannot start {}: {}", self, std::strerror(rc)));
        running.push_back({pid, next, std::chrono::steady_clock::now()});
        ++next;
      }
      int status = 0;
      const pid_t pid = waitpid(-1, &status, 0);
      if (pid < 0) {
        if (errno == EINTR) continue;
        throw std::runtime_error(fmt::format("waitpid: {}", std::strerror(errno)));
      }
      const auto it = std::find_if(running.begin(), running.end(), [&](const Child& c) { return c.pid == pid; });
      if (it == running.end()) continue;
      const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - it->start).count();
      writeStatus(o / names[it->index], sets[it->index], code, wall);
      ++done;
      failed += code != 0;
      const Row row = readRow(o / names[it->index]);
      fmt::print(stderr, "[{}/{}] {}: {} ({:.1f} s){}\n", done, sets.size(), names[it->index], row.status, wall,
                 row.error.empty() ? "" : ": " + row.error);
      running.erase(it);
    }
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!*no_summary) {
      summarize(o);
      fmt::print("wrote {} and {}\n", (o / "summary.csv").string(), (o / "summary.html").string());
    }
    fmt::print("{} recordings in {:.1f} s with {} at once: {} ok, {} failed{}\n", done, total, j, done - failed, failed,
               stop ? fmt::format(", {} not started (interrupted)", sets.size() - next) : "");
    if (stop) return 130;
    return failed ? 1 : 0;
  }};
}

}  // namespace omniloc::apps
