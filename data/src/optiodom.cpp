#include <omniloc/data/optiodom.h>

#include <omniloc/data/error.h>

#include <cmath>
#include <map>
#include <numbers>

#include <fmt/format.h>

#include "csv.h"
#include "platform_check.h"

namespace omniloc::data {

OptiOdomMetadata readOptiOdomMetadata(const std::filesystem::path& path) {
  detail::LineReader reader(path);
  std::map<std::string, std::vector<double>> rows;
  std::map<std::string, int> row_line;
  OptiOdomMetadata meta;
  std::string_view line;
  while (reader.next(line)) {
    if (line.empty()) continue;
    auto f = detail::splitFields(line, ',');
    std::string key(f[0]);
    if (key == "type") {
      meta.type = f.size() > 1 ? std::string(f[1]) : "";
      continue;
    }
    std::vector<double> values;
    for (size_t i = 1; i < f.size(); ++i)
      if (!f[i].empty()) values.push_back(reader.parseDouble(f[i], fmt::format("{}[{}]", key, i)));
    rows[key] = values;
    row_line[key] = reader.lineNumber();
  }
  auto need = [&](const std::string& key, size_t n) {
    if (!rows.count(key)) reader.fail(key, "missing row");
    if (rows[key].size() != n)
      throw InputError(reader.file(), row_line[key], key,
                       fmt::format("needs {} values for type {}, got {}", n, meta.type, rows[key].size()));
    for (double v : rows[key])
      if (!(v > 0)) throw InputError(reader.file(), row_line[key], key, "values must be positive");
    return rows[key];
  };
  if (meta.type != "omni4" && meta.type != "omni3")
    reader.fail("type", fmt::format("only the omni4 and omni3 models are supported, got \"{}\"", meta.type));
  const bool omni3 = meta.type == "omni3";
  meta.L_m = need("Li", omni3 ? 1 : 2);
  meta.D_m = need("Di", omni3 ? 3 : 4);
  for (const char* key : {"ngear", "encRes"}) {
    if (!rows.count(key)) continue;  // older files: revolutions (1)
    const double v = need(key, 1).front();
    if (v != std::round(v)) throw InputError(reader.file(), row_line[key], key, fmt::format("{} is not a whole number", v));
    (std::string(key) == "ngear" ? meta.ngear : meta.enc_res) = v;
  }
  if (omni3 && meta.ngear * meta.enc_res == 1)
    throw InputError(reader.file(), row_line.count("encRes") ? row_line["encRes"] : 0, "encRes",
                     "omni3 files hold ticks: ngear * encRes must give the ticks per wheel revolution");
  // Finite values can still overflow the kinematics (e.g. 1e308 m): blame Li if unit wheels
  // already overflow, else Di.
  OptiOdomMetadata unit = meta;
  unit.D_m.assign(meta.D_m.size(), 1.0);
  std::string field;
  for (const OptiOdomMetadata* m : {&unit, &meta}) {
    const std::string problem = detail::kinematicsProblem(optiOdomPlatform(*m), field);
    if (!problem.empty()) {
      const std::string key = m == &unit ? "Li" : "Di";
      throw InputError(reader.file(), row_line[key], key, problem);
    }
  }
  return meta;
}

OptiOdomRun readOptiOdomRun(const std::filesystem::path& path, int wheel_count, double counts_per_unit) {
  detail::LineReader reader(path);
  OptiOdomRun run;
  run.encoders.wheel_count = wheel_count;
  std::vector<int64_t> total(static_cast<size_t>(wheel_count), 0);
  std::string_view line;
  const size_t columns = 4 + static_cast<size_t>(wheel_count);
  while (reader.next(line)) {
    if (line.empty()) reader.fail("", "empty line");
    auto f = detail::splitFields(line, ',');
    if (f.size() != columns)
      reader.fail("", fmt::format("expected {} columns (t,x,y,theta,w1..w{}), got {}", columns,
                                  wheel_count, f.size()));
    const double t = reader.parseDouble(f[0], "t");
    const double x = reader.parseDouble(f[1], "x_gt");
    const double y = reader.parseDouble(f[2], "y_gt");
    const double theta = reader.parseDouble(f[3], "theta_gt");
    if (!run.groundtruth.empty() && !(t > run.groundtruth.t_s.back()))
      reader.fail("t", fmt::format("time does not increase ({} after {})", t, run.groundtruth.t_s.back()));
    for (int i = 0; i < wheel_count; ++i) {
      const std::string field = fmt::format("w{}", i + 1);
      const double counts = reader.parseDouble(f[4 + static_cast<size_t>(i)], field) * counts_per_unit;
      const double whole = std::round(counts);
      if (std::abs(counts - whole) > 2e-5) {
        if (counts_per_unit == 1.0)
          reader.fail(field, fmt::format("{} ticks is not a whole number", f[4 + static_cast<size_t>(i)]));
        reader.fail(field, fmt::format("{} rev is not a whole number of 1/{} rev (off by {:.3g} counts)",
                                       f[4 + static_cast<size_t>(i)], counts_per_unit, counts - whole));
      }
      // Beyond 2^53 counts a double holds no fraction to check, and int64 totals overflow.
      if (!(std::abs(whole) < 9007199254740992.0) ||
          __builtin_add_overflow(total[static_cast<size_t>(i)], static_cast<int64_t>(whole), &total[static_cast<size_t>(i)]))
        reader.fail(field, fmt::format("{} rev: count out of range", f[4 + static_cast<size_t>(i)]));
      run.encoders.ticks.push_back(total[static_cast<size_t>(i)]);
    }
    run.encoders.t_encoder_s.push_back(t);
    run.groundtruth.push_back(t, mrpt::math::TPose2D(x, y, theta));
  }
  if (run.groundtruth.empty()) reader.fail("", "no samples");
  return run;
}

Platform optiOdomPlatform(const OptiOdomMetadata& meta) {
  const double pi = std::numbers::pi;
  if (meta.type == "omni3") {
    const double L = meta.L_m[0], s3 = std::sqrt(3.0) / 2;
    Platform p;
    p.wheel_radius_m = meta.D_m[0] / 2;
    p.half_base_m = L;
    p.gear_ratio = meta.ngear;
    p.encoder_counts_per_rev = meta.enc_res;
    p.encoder_bits = 0;
    // Drive directions are the authors' rows; positions perpendicular to them at L, so that
    // p_i x a_i = -L.
    p.wheels = {
        {Eigen::Vector2d(L / 2, -L * s3), 7 * pi / 6, 0.0, meta.D_m[0] / 2},
        {Eigen::Vector2d(L / 2, L * s3), -pi / 6, 0.0, meta.D_m[1] / 2},
        {Eigen::Vector2d(-L, 0.0), pi / 2, 0.0, meta.D_m[2] / 2},
    };
    return p;
  }
  const double hx = meta.L_m[0] / 2, hy = meta.L_m[1] / 2;
  Platform p;
  p.wheel_radius_m = meta.D_m[0] / 2;
  p.half_base_m = (meta.L_m[0] + meta.L_m[1]) / 2;
  p.gear_ratio = 1.0;
  p.encoder_counts_per_rev = kOptiOdomCountsPerRev;
  p.encoder_bits = 0;
  // Drive direction and roller angle chosen so that a_i gives the authors' rows.
  p.wheels = {
      {Eigen::Vector2d(hx, hy), 0.0, -pi / 4, meta.D_m[0] / 2},
      {Eigen::Vector2d(hx, -hy), pi, pi / 4, meta.D_m[1] / 2},
      {Eigen::Vector2d(-hx, hy), 0.0, pi / 4, meta.D_m[2] / 2},
      {Eigen::Vector2d(-hx, -hy), pi, -pi / 4, meta.D_m[3] / 2},
  };
  return p;
}

std::vector<std::filesystem::path> importOptiOdom(const std::vector<std::filesystem::path>& runs,
                                                  const std::filesystem::path& metadata,
                                                  const std::filesystem::path& out_dir) {
  const OptiOdomMetadata meta = readOptiOdomMetadata(metadata);
  const Platform platform = optiOdomPlatform(meta);
  std::vector<std::filesystem::path> written;
  for (size_t i = 0; i < runs.size(); ++i) {
    const OptiOdomRun run = readOptiOdomRun(runs[i], meta.wheelCount(), meta.countsPerUnit());
    const std::filesystem::path dir = out_dir / fmt::format("run-{:02d}", i + 1);
    std::filesystem::create_directories(dir);
    writePlatform(platform, dir / "platform.yaml");
    writeEncoders(run.encoders, dir / "encoders.csv");
    writeTum(run.groundtruth, dir / "groundtruth.tum");
    written.push_back(dir);
  }
  return written;
}

}  // namespace omniloc::data
