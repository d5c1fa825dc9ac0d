#include <omniloc/replay/report.h>

#include <omniloc/odometry/slip.h>
#include <omniloc/replay/slip_camera.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <fmt/os.h>
#include <mrpt/core/bits_math.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

namespace omniloc::replay {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

// Single-quoted for /bin/sh.
std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Every step-th index so that a curve has at most max_points points (the last one kept).
size_t stride(size_t n, size_t max_points = 2500) { return std::max<size_t>(1, (n + max_points - 1) / max_points); }

void writeXy(const data::Trajectory& t, const fs::path& path) {
  auto f = fmt::output_file(path.string());
  const size_t s = stride(t.size());
  for (size_t k = 0; k < t.size(); k += s) f.print("{:.6f} {:.7f} {:.7f}\n", t.t_s[k], t.T_world_body[k].x, t.T_world_body[k].y);
}

// t, position error [mm], heading error [deg] against the interpolated ground truth.
bool writeErrors(const data::Trajectory& gt, const data::Trajectory& t, const fs::path& path) {
  auto f = fmt::output_file(path.string());
  const size_t s = stride(t.size());
  bool any = false;
  for (size_t k = 0; k < t.size(); k += s) {
    mrpt::math::TPose2D g;
    if (!data::interpolate(gt, t.t_s[k], g)) continue;
    const mrpt::math::TPose2D& e = t.T_world_body[k];
    f.print("{:.6f} {:.6f} {:.6f}\n", t.t_s[k], 1e3 * std::hypot(e.x - g.x, e.y - g.y),
            mrpt::math::wrapToPi(e.phi - g.phi) * 180.0 / std::numbers::pi);
    any = true;
  }
  return any;
}

// Residual per wheel, summed over the slip window: e_i = n_i * sum_k n . dtheta_k (slip.h).
bool writeResidual(const ReplayResult& r, const fs::path& path) {
  const odometry::DecodedEncoders& dec = r.odometry.decoded;
  if (r.platform.wheelCount() != 4 || dec.size() < 3) return false;
  const Eigen::VectorXd n = odometry::nullVector(data::wheelJacobian(r.platform.layout()));
  const double dt = (dec.t_s.back() - dec.t_s.front()) / static_cast<double>(dec.size() - 1);
  const size_t W = std::max<size_t>(1, static_cast<size_t>(std::lround(odometry::SlipOptions{}.window_s / dt)));
  std::vector<double> s(dec.size(), 0.0);
  for (size_t k = 1; k < dec.size(); ++k) s[k] = dec.excluded[k] ? 0.0 : n.dot(dec.dtheta.col(static_cast<Eigen::Index>(k)));
  auto f = fmt::output_file(path.string());
  double acc = 0;
  const size_t st = stride(dec.size(), 4000);
  for (size_t k = 1; k < dec.size(); ++k) {
    acc += s[k];
    if (k > W) acc -= s[k - W];
    if (k % st) continue;
    f.print("{:.6f} {:.6e} {:.6e} {:.6e} {:.6e}\n", dec.t_s[k], n(0) * acc, n(1) * acc, n(2) * acc, n(3) * acc);
  }
  return true;
}

std::string num(double v, int digits = 6) { return fmt::format("{:.{}f}", v, digits); }

std::string calibrationTable(const ReplayResult& r) {
  std::string h = "<table><tr><th>parameter</th><th>nominal</th><th>in use</th><th>1-sigma</th>";
  std::optional<nlohmann::json> truth;
  const fs::path tj = r.dataset.folder / "truth.json";
  if (fs::exists(tj)) {
    try {
      truth = nlohmann::json::parse(readFile(tj));
    } catch (const std::exception& e) {
      spdlog::warn("{}: not read for the report: {}", tj.string(), e.what());
    }
  }
  if (truth) h += "<th>truth (truth.json)</th>";
  h += "</tr>\n";
  const std::vector<data::WheelGeometry> nominal = r.dataset.platform.layout();
  const std::optional<data::Calibration>& c = r.calibration;
  auto row = [&](const std::string& name, double nom, std::optional<double> use, std::optional<double> sigma,
                 std::optional<double> t, int digits) {
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td>", name, num(nom, digits),
                     use ? num(*use, digits) : "", sigma && *sigma > 0 ? fmt::format("{:.2e}", *sigma) : "held / unknown");
    if (truth) h += fmt::format("<td>{}</td>", t ? num(*t, digits) : "");
    h += "</tr>\n";
  };
  for (size_t i = 0; i < nominal.size(); ++i) {
    std::optional<double> t;
    if (truth && truth->contains("wheel_radii_m") && i < (*truth)["wheel_radii_m"].size())
      t = (*truth)["wheel_radii_m"][i].get<double>();
    row(fmt::format("wheel {} radius [m]", i + 1), nominal[i].radius_m,
        c ? std::optional<double>(c->wheel_radii_m[i]) : std::nullopt,
        c && i < c->wheel_radii_sigma_m.size() ? std::optional<double>(c->wheel_radii_sigma_m[i]) : std::nullopt, t, 6);
  }
  row("half base [m]", r.dataset.platform.half_base_m, c ? std::optional<double>(c->half_base_m) : std::nullopt,
      c ? c->half_base_sigma_m : std::nullopt,
      truth && truth->contains("half_base_m") ? std::optional<double>((*truth)["half_base_m"].get<double>()) : std::nullopt, 6);
  if (c && c->roller_angle_scale) row("roller tan scale", 1.0, c->roller_angle_scale, c->roller_angle_scale_sigma, std::nullopt, 6);
  if (c && c->camera_time_offset_s)
    row("camera time offset [s]", 0.0, c->camera_time_offset_s, c->camera_time_offset_sigma_s,
        truth && truth->contains("camera_time_offset_s")
            ? std::optional<double>((*truth)["camera_time_offset_s"].get<double>()) : std::nullopt, 6);
  h += "</table>\n";
  h += fmt::format("<p>Source: {}.", escape(r.calibration_source));
  if (r.calibration_run) {
    const fusion::CalibrationResult& cr = *r.calibration_run;
    h += fmt::format(" {} segments ({} excluded as slip), normalised rms {:.3f} &rarr; {:.3f}, sigma0 {:.3f}, "
                     "{} iterations{}.", cr.segments, cr.segments_excluded, cr.rms_before, cr.rms_after, cr.sigma0,
                     cr.iterations, cr.converged ? "" : " (NOT converged)");
    for (const std::string& w : cr.warnings) h += "<br>warning: " + escape(w);
  }
  return h + "</p>\n";
}

// The frame kept while tracking (first with all three LEDs from the middle on), the used LED centres circled; "" if none.
std::string framePng(const ReplayResult& r, std::string& caption) {
  if (!r.track || !r.dataset.video) return "";
  const std::vector<vision::TrackResult>& res = r.track->results;
  const size_t best = r.report_frame.first;
  if (r.report_frame.second.empty() || best >= res.size()) return "";
  const cv::Mat& frame = r.report_frame.second;
  cv::Mat bgr;
  if (frame.channels() == 1) cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
  else bgr = frame.clone();
  if (bgr.depth() != CV_8U) bgr.convertTo(bgr, CV_8U, 1.0 / 256);
  const cv::Scalar colours[3] = {{60, 60, 255}, {60, 220, 60}, {255, 140, 40}};
  const vision::TrackResult& t = res[best];
  for (int i = 0; i < 3; ++i) {
    if (!t.led_used[static_cast<size_t>(i)]) continue;
    const cv::Point2d c(t.led_px[static_cast<size_t>(i)].x(), t.led_px[static_cast<size_t>(i)].y());
    cv::circle(bgr, c, 7, colours[i], 1, cv::LINE_AA);
    cv::putText(bgr, fmt::format("{}", i + 1), c + cv::Point2d(8, -7), cv::FONT_HERSHEY_SIMPLEX, 0.35, colours[i], 1,
                cv::LINE_AA);
  }
  // The AprilTag's corners: its outline, corner 1 marked.
  std::vector<cv::Point> outline;
  for (const Eigen::Vector2d& p : t.marker_corners_px) outline.emplace_back(cvRound(p.x()), cvRound(p.y()));
  if (!outline.empty()) {
    cv::polylines(bgr, outline, true, colours[1], 1, cv::LINE_AA);
    cv::circle(bgr, outline[0], 4, colours[0], 1, cv::LINE_AA);
  }
  // Zoom on the marker: a crop around its centre, magnified 2.5x (nearest neighbour: pixels stay visible).
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  if (!t.marker_corners_px.empty())
    for (const Eigen::Vector2d& p : t.marker_corners_px) centre += p / static_cast<double>(t.marker_corners_px.size());
  else
    for (int i = 0; i < 3; ++i) centre += t.led_px[static_cast<size_t>(i)] / 3.0;
  const int cw = std::min(bgr.cols, 280), ch = std::min(bgr.rows, 200);
  const int x0 = std::clamp(static_cast<int>(centre.x()) - cw / 2, 0, bgr.cols - cw);
  const int y0 = std::clamp(static_cast<int>(centre.y()) - ch / 2, 0, bgr.rows - ch);
  cv::Mat zoom;
  cv::resize(bgr(cv::Rect(x0, y0, cw, ch)), zoom, cv::Size(), 2.5, 2.5, cv::INTER_NEAREST);
  std::vector<uchar> png;
  cv::imencode(".png", zoom, png);
  caption = fmt::format("Frame {} (t_camera {:.3f} s), pixels ({}, {}) to ({}, {}) magnified 2.5x: {}; pose x {:.4f} m, y {:.4f} m, phi {:.2f} deg.",
                        r.dataset.frames->frame[best], r.dataset.frames->t_camera_s[best], x0, y0, x0 + cw, y0 + ch,
                        t.marker_corners_px.empty() ? "detected LEDs circled" : "the AprilTag outlined, corner 1 circled",
                        t.T_world_body.x,
                        t.T_world_body.y, t.T_world_body.phi * 180.0 / std::numbers::pi);
  return base64(std::string(png.begin(), png.end()));
}

std::string metricsTable(const ReplayResult& r) {
  if (r.metrics.empty()) return "<p>No groundtruth.tum: no accuracy figures.</p>\n";
  std::string h = "<table><tr><th>trajectory</th><th>matched</th><th>ATE rmse [mm]</th><th>ATE max [mm]</th>"
                  "<th>heading rmse [deg]</th><th>heading max [deg]</th><th>RPE(1 s) trans rmse [mm]</th>"
                  "<th>ATE rmse SE(2)-aligned [mm]</th></tr>\n";
  for (const char* name : {"camera", "fused", "odometry"}) {
    auto it = r.metrics.find(name);
    if (it == r.metrics.end() || !it->second.count("none")) continue;
    const data::EvaluationResult& e = it->second.at("none");
    const auto se2 = it->second.find("se2");
    h += fmt::format("<tr><td>{}</td><td>{}</td><td>{:.4f}</td><td>{:.4f}</td><td>{:.4f}</td><td>{:.4f}</td><td>{}</td>"
                     "<td>{}</td></tr>\n",
                     name, e.matched, 1e3 * e.ate_m.rmse, 1e3 * e.ate_m.max, e.heading_deg.rmse, e.heading_deg.max,
                     e.rpe_translation_m.empty() ? "n/a" : fmt::format("{:.4f}", 1e3 * e.rpe_translation_m.rmse),
                     se2 != it->second.end() ? fmt::format("{:.4f}", 1e3 * se2->second.ate_m.rmse) : "");
  }
  return h + "</table><p>Against groundtruth.tum on the encoder clock, no alignment unless stated (metrics.json has "
             "every figure; <code>omniloc evaluate</code> gives the same).</p>\n";
}

std::string slipTable(const ReplayResult& r) {
  if (r.odometry.slips.empty()) return "<p>No slip intervals detected.</p>\n";
  std::string h = "<table><tr><th>#</th><th>t_start [s]</th><th>t_end [s]</th><th>wheel</th><th>peak [rad]</th>"
                  "<th>confidence</th></tr>\n";
  const size_t shown = std::min<size_t>(r.odometry.slips.size(), 40);
  for (size_t k = 0; k < shown; ++k) {
    const odometry::SlipInterval& s = r.odometry.slips[k];
    h += fmt::format("<tr><td>{}</td><td>{:.3f}</td><td>{:.3f}</td><td>{}</td><td>{:.4f}</td><td>{:.2f}</td></tr>\n", k + 1,
                     s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad, s.confidence);
  }
  h += "</table>\n";
  if (shown < r.odometry.slips.size())
    h += fmt::format("<p>First {} of {} intervals shown; all are in slip.csv.</p>\n", shown, r.odometry.slips.size());
  return h;
}

struct Plot {
  std::string title, file, caption;
};

}  // namespace

std::string base64(const std::string& bytes) {
  static constexpr char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint32_t(uint8_t(bytes[i])) << 16) | (uint32_t(uint8_t(bytes[i + 1])) << 8) | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += kTable[(v >> s) & 63];
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (uint32_t(uint8_t(bytes[i])) << 16) | (uint32_t(uint8_t(bytes[i + 1])) << 8);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string gnuplotCommand() {
  const char* env = std::getenv("OMNILOC_GNUPLOT");
  return env && *env ? env : "gnuplot";
}

void writeReport(const ReplayResult& r, const std::filesystem::path& path) {
  const fs::path tmp = fs::temp_directory_path() / fmt::format("omniloc-report-{}", std::random_device{}());
  fs::create_directories(tmp);
  auto term = [](int height) {
    return fmt::format("set terminal svg size 900,{} dynamic font 'Helvetica,13' background '#ffffff'\n", height);
  };
  std::string script = "set encoding utf8\nset grid lc rgb '#dddddd'\nset key outside right top\n";
  std::vector<Plot> plots;
  const data::Trajectory* gt = r.dataset.groundtruth ? &*r.dataset.groundtruth : nullptr;
  struct Curve {
    const char* name;
    const data::Trajectory* t;
    const char* colour;
  };
  std::vector<Curve> curves;
  if (gt) curves.push_back({"ground truth", gt, "#000000"});
  curves.push_back({"odometry", &r.odometry_world, "#d62728"});
  if (r.camera && !r.camera->empty()) curves.push_back({"camera", &*r.camera, "#1f77b4"});
  if (r.fused && !r.fused->empty()) curves.push_back({"fused", &*r.fused, "#2ca02c"});

  // Trajectories over the floor.
  std::string plot_xy;
  for (const Curve& c : curves) {
    const std::string f = fmt::format("xy_{}.dat", c.name[0] == 'g' ? "gt" : c.name);
    writeXy(*c.t, tmp / f);
    plot_xy += fmt::format("{}'{}' using 2:3 with lines lw {} lc rgb '{}' title '{}'", plot_xy.empty() ? "plot " : ", ",
                           (tmp / f).string(), c.name[0] == 'g' ? 3 : 1.5, c.colour, c.name);
  }
  script += term(640) + fmt::format("set output '{}'\n", (tmp / "xy.svg").string()) +
            "set size ratio -1\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n" + plot_xy + "\nset size noratio\nset size 1,1\n";
  plots.push_back({"Trajectories over the floor", "xy.svg",
                   "World frame (floor), encoder clock. Odometry is anchored at the first camera pose (or ground truth)."});

  // Errors against ground truth.
  if (gt) {
    std::string pe, he;
    for (const Curve& c : curves) {
      if (c.t == gt) continue;
      const std::string f = fmt::format("err_{}.dat", c.name);
      if (!writeErrors(*gt, *c.t, tmp / f)) continue;
      pe += fmt::format("{}'{}' using 1:2 with lines lw 1.2 lc rgb '{}' title '{}'", pe.empty() ? "plot " : ", ",
                        (tmp / f).string(), c.colour, c.name);
      he += fmt::format("{}'{}' using 1:3 with lines lw 1.2 lc rgb '{}' title '{}'", he.empty() ? "plot " : ", ",
                        (tmp / f).string(), c.colour, c.name);
    }
    if (!pe.empty()) {
      script += term(620) + fmt::format("set output '{}'\n", (tmp / "err.svg").string()) +
                "set multiplot layout 2,1\nset xlabel 't [s] (encoder clock)'\nset ylabel 'position error [mm]'\n"
                "set logscale y\nset format y '%g'\n" + pe + "\nunset logscale y\nset ylabel 'heading error [deg]'\n" + he +
                "\nunset multiplot\n";
      plots.push_back({"Error against ground truth", "err.svg",
                       "Position error (log scale) and signed heading error, ground truth interpolated at each pose."});
    }
  }

  // Slip residual per wheel (and, with a video, each wheel's disagreement with the camera).
  bool camera_d = false;
  if (r.camera && r.camera->size() > 2 && r.platform.wheelCount() == 4) {
    const std::vector<Eigen::VectorXd> rows =
        cameraDisagreement(r.odometry.decoded, r.platform, *r.camera, CameraSlipOptions{}.margin_s * 2);
    auto f = fmt::output_file((tmp / "camera_d.dat").string());
    for (const Eigen::VectorXd& row : rows) f.print("{:.6f} {:.6e} {:.6e} {:.6e} {:.6e}\n", row(0), row(1), row(2), row(3), row(4));
    camera_d = !rows.empty();
  }
  if (writeResidual(r, tmp / "residual.dat")) {
    std::string s = term(760) + fmt::format("set output '{}'\n", (tmp / "residual.svg").string()) +
                    "set multiplot layout 4,1 margins 0.12,0.97,0.08,0.97 spacing 0,0.015\nunset key\nset format x ''\n"
                    "unset xlabel\nset format y '%.1e'\n";
    for (int w = 0; w < 4; ++w) {
      for (const odometry::SlipInterval& iv : r.odometry.slips)
        if (iv.wheel == w)
          s += fmt::format("set object rect from {:.4f}, graph 0 to {:.4f}, graph 1 back fc rgb '#ffb347' fs solid 0.5 "
                           "noborder\n", iv.t_start_s, std::max(iv.t_end_s, iv.t_start_s + 0.02));
      if (w == 3) s += "set format x '%g'\nset xlabel 't [s] (encoder clock)'\n";
      if (w == 0 && camera_d) s += "set key inside top right horizontal\n";
      s += fmt::format("set ylabel 'wheel {} [rad]'\nplot '{}' using 1:{} with lines lw 1 lc rgb '#444444' title "
                       "'encoder residual n_i S'", w + 1, (tmp / "residual.dat").string(), w + 2);
      if (camera_d)
        s += fmt::format(", '{}' using 1:{} with lines lw 1 lc rgb '#1f77b4' title 'wheel turn - J camera twist'",
                         (tmp / "camera_d.dat").string(), w + 2);
      s += "\nunset key\nunset object\n";
    }
    script += s + "unset multiplot\nunset xlabel\nset format x '%g'\nset format y '%g'\nset key\n";
    plots.push_back({"Slip residual per wheel", "residual.svg",
                     "Grey: e_i = n_i &middot; S, the redundant-wheel residual summed over the 0.1 s slip window "
                     "(slip.h; the same signal on every wheel up to sign: it cannot tell the wheels apart). Blue (with "
                     "a video): wheel i's turn minus J_i times the camera's body motion over 0.2 s, which singles out "
                     "the slipping wheel (slip_camera.h). Shaded: detected slip intervals on the wheel they were "
                     "attributed to."});
  }

  const fs::path script_file = tmp / "report.gp";
  std::ofstream(script_file) << script;
  const std::string cmd = shellQuote(gnuplotCommand()) + " " + shellQuote(script_file.string()) + " > " +
                          shellQuote((tmp / "gnuplot.log").string()) + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::string plot_note;
  if (rc != 0) {
    std::string log = readFile(tmp / "gnuplot.log");
    if (log.size() > 600) log = log.substr(0, 600) + " ...";
    plot_note = fmt::format("Plots not drawn: '{}' failed (exit status {}): {}. Install gnuplot (Debian gnuplot-nox, "
                            "scripts/install-deps.sh) and run replay again.",
                            gnuplotCommand(), rc, log.empty() ? "no output" : log);
    spdlog::warn("report.html without plots: {}", plot_note);
  }

  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n";
  h += fmt::format("<title>omniloc replay: {}</title>\n", escape(r.dataset.folder.filename().string()));
  h += "<style>body{font-family:Helvetica,Arial,sans-serif;max-width:960px;margin:1.5em auto;color:#222;padding:0 1em}"
       "h1{font-size:1.5em;margin-bottom:0.2em}h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:2px;"
       "margin-top:1.6em}table{border-collapse:collapse;margin:0.5em 0;font-size:0.92em}"
       "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f2f2f2}"
       "td:first-child,th:first-child{text-align:left}img{max-width:100%;display:block;margin:0.4em 0}"
       ".note{background:#fff4e0;border:1px solid #f0b060;padding:0.6em}"
       ".fail{background:#fde8e8;border:1px solid #d04040;padding:0.6em}.cap{color:#555;font-size:0.9em}"
       "ul{padding-left:1.3em}code{font-size:0.95em}</style>\n</head><body>\n";
  h += fmt::format("<h1>omniloc replay: {}</h1>\n", escape(r.dataset.folder.string()));
  h += fmt::format("<p>{} encoder samples over {:.1f} s, {} wheels{}.</p>\n", r.dataset.encoders.size(),
                   r.dataset.encoders.size() ? r.dataset.encoders.t_encoder_s.back() - r.dataset.encoders.t_encoder_s.front() : 0.0,
                   r.platform.wheelCount(),
                   r.track ? fmt::format(", {} video frames ({} with a pose)", r.track->frames,
                                         r.track->posed())
                           : ", no video");
  if (!r.failures.empty()) {
    h += "<div class=\"fail\"><b>Replay could not do everything expected of this recording:</b><ul>\n";
    for (const std::string& f : r.failures) h += "<li>" + escape(f) + "</li>\n";
    h += "</ul></div>\n";
  }
  if (!plot_note.empty()) h += "<p class=\"note\">" + escape(plot_note) + "</p>\n";
  h += "<h2>Accuracy</h2>\n" + metricsTable(r);
  for (const Plot& p : plots) {
    if (!plot_note.empty()) break;
    const std::string svg = readFile(tmp / p.file);
    if (svg.empty()) continue;
    h += fmt::format("<h2>{}</h2>\n<img alt=\"{}\" src=\"data:image/svg+xml;base64,{}\">\n<p class=\"cap\">{}</p>\n", p.title,
                     p.title, base64(svg), p.caption);
  }
  h += "<h2>Slip intervals</h2>\n" + slipTable(r);
  h += "<h2>Calibration</h2>\n" + calibrationTable(r);
  std::string caption;
  const std::string png = framePng(r, caption);
  if (!png.empty())
    h += fmt::format("<h2>Video frame</h2>\n<img alt=\"video frame\" src=\"data:image/png;base64,{}\">\n<p class=\"cap\">{}</p>\n",
                     png, escape(caption));
  h += "<h2>What replay did</h2>\n<ul>\n";
  for (const std::string& n : r.notes) h += "<li>" + escape(n) + "</li>\n";
  h += "</ul>\n";
  const StageTimes& t = r.times;
  h += fmt::format("<p class=\"cap\">Stage times: loading {:.2f} s; video {:.2f} s (decoding {:.2f} s summed over "
                   "the decoder threads, {}; tracking {:.2f} s beside it); calibration {:.2f} s, odometry {:.2f} s, "
                   "fusion {:.2f} s, outputs and scores {:.2f} s; {:.2f} s in all.</p>\n",
                   t.load_s, t.video_s, t.decode_s, escape(r.decoding.empty() ? "no video" : r.decoding), t.track_s,
                   t.calibrate_s, t.odometry_s, t.fusion_s, t.outputs_s, t.wall_s);
  h += "<p class=\"cap\">Files: ";
  for (size_t k = 0; k < r.written.size(); ++k)
    h += (k ? ", " : "") + std::string("<code>") + escape(r.written[k].filename().string()) + "</code>";
  h += ". Formats: docs/replay.md.</p>\n</body></html>\n";
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write file", path.string()));
  out << h;
  std::error_code ec;
  fs::remove_all(tmp, ec);
}

}  // namespace omniloc::replay
