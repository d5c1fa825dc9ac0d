#include <omniloc/controller/trajectory.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void checkLimits(const MotionLimits& l, const char* who) {
  auto finitePositive = [&](double v, const char* name) {
    if (!std::isfinite(v) || !(v > 0))
      throw std::invalid_argument(
          fmt::format("{}: {} must be finite and > 0, got {}", who, name, v));
  };
  auto positive = [&](double v, const char* name) {
    if (!(v > 0))
      throw std::invalid_argument(fmt::format("{}: {} must be > 0, got {}", who, name, v));
  };
  finitePositive(l.v_max_mps, "v_max_mps");
  finitePositive(l.omega_max_radps, "omega_max_radps");
  positive(l.a_max_mps2, "a_max_mps2");
  positive(l.alpha_max_radps2, "alpha_max_radps2");
}

}  // namespace

TrapezoidProfile::TrapezoidProfile(double distance, double v_max, double a_max) {
  if (!std::isfinite(distance) || distance < 0 || !std::isfinite(v_max) || !(v_max > 0) ||
      !(a_max > 0))
    throw std::invalid_argument(
        fmt::format("TrapezoidProfile: need distance >= 0, v_max > 0, a_max > 0; got {}, {}, {}",
                    distance, v_max, a_max));
  distance_ = distance;
  a_ = a_max;
  if (distance == 0) return;
  if (std::isinf(a_max)) {
    v_peak_ = v_max;
    t_cruise_s_ = distance / v_max;
  } else if (distance >= v_max * v_max / a_max) {
    v_peak_ = v_max;
    t_acc_s_ = v_max / a_max;
    t_cruise_s_ = (distance - v_max * v_max / a_max) / v_max;
  } else {
    t_acc_s_ = std::sqrt(distance / a_max);
    v_peak_ = a_max * t_acc_s_;
  }
}

void TrapezoidProfile::evaluate(double t, double& s, double& v, double& a) const {
  const double T = duration_s();
  if (t <= 0) {
    s = v = a = 0.0;
  } else if (t < t_acc_s_) {
    s = 0.5 * a_ * t * t;
    v = a_ * t;
    a = a_;
  } else if (t < t_acc_s_ + t_cruise_s_) {
    s = 0.5 * v_peak_ * t_acc_s_ + v_peak_ * (t - t_acc_s_);
    v = v_peak_;
    a = 0.0;
  } else if (t < T) {  // only reached with a finite acceleration (t_acc_s_ > 0)
    const double tau = T - t;
    s = distance_ - 0.5 * a_ * tau * tau;
    v = a_ * tau;
    a = -a_;
  } else {
    s = distance_;
    v = a = 0.0;
  }
}

Path::Path(const Eigen::Vector3d& x_start_world) : x_start_(x_start_world), x_end_(x_start_world) {
  if (!x_start_world.allFinite()) throw std::invalid_argument("Path: start pose is not finite");
}

void Path::push(Segment segment, double duration_s) {
  segment.t_start_s = this->duration_s();
  segment.t_end_s = segment.t_start_s + duration_s;
  segments_.push_back(segment);
}

Path& Path::moveTo(const Eigen::Vector3d& x_goal_world, const MotionLimits& limits) {
  checkLimits(limits, "Path::moveTo");
  if (!x_goal_world.allFinite()) throw std::invalid_argument("Path::moveTo: goal is not finite");
  Segment seg;
  seg.kind = Kind::kMove;
  seg.x0 = x_end_;
  seg.delta = x_goal_world - x_end_;  // phi unwrapped: several turns are allowed
  const double d_xy = seg.delta.head<2>().norm(), d_phi = std::abs(seg.delta.z());
  if (d_xy == 0 && d_phi == 0) return *this;  // nothing to move: no segment
  // One shared profile s in [0, 1]: the tightest normalised bound of both axes.
  double v = kInf, a = kInf;
  if (d_xy > 0) {
    v = std::min(v, limits.v_max_mps / d_xy);
    a = std::min(a, limits.a_max_mps2 / d_xy);
  }
  if (d_phi > 0) {
    v = std::min(v, limits.omega_max_radps / d_phi);
    a = std::min(a, limits.alpha_max_radps2 / d_phi);
  }
  seg.profile = TrapezoidProfile(1.0, v, a);
  x_end_ = x_goal_world;
  push(seg, seg.profile.duration_s());
  return *this;
}

Path& Path::line(const Eigen::Vector2d& p_goal_world_m, const MotionLimits& limits) {
  return moveTo(Eigen::Vector3d(p_goal_world_m.x(), p_goal_world_m.y(), x_end_.z()), limits);
}

Path& Path::spin(double dphi_rad, const MotionLimits& limits) {
  if (!std::isfinite(dphi_rad)) throw std::invalid_argument("Path::spin: angle is not finite");
  return moveTo(x_end_ + Eigen::Vector3d(0, 0, dphi_rad), limits);
}

Path& Path::arc(const Eigen::Vector2d& p_centre_world_m, double sweep_rad,
                const MotionLimits& limits, bool heading_follows) {
  checkLimits(limits, "Path::arc");
  if (std::isinf(limits.a_max_mps2) || (heading_follows && std::isinf(limits.alpha_max_radps2)))
    throw std::invalid_argument("Path::arc: needs finite acceleration limits");
  if (!p_centre_world_m.allFinite() || !std::isfinite(sweep_rad))
    throw std::invalid_argument("Path::arc: centre or sweep not finite");
  Segment seg;
  seg.kind = Kind::kArc;
  seg.x0 = x_end_;
  seg.centre = p_centre_world_m;
  const Eigen::Vector2d r = x_end_.head<2>() - p_centre_world_m;
  seg.radius_m = r.norm();
  if (!(seg.radius_m > 1e-9))
    throw std::invalid_argument("Path::arc: the current position lies on the centre");
  if (sweep_rad == 0) return *this;
  seg.angle0_rad = std::atan2(r.y(), r.x());
  seg.direction = sweep_rad > 0 ? 1.0 : -1.0;
  seg.heading_follows = heading_follows;
  const double R = seg.radius_m;
  double a_t = limits.a_max_mps2 / std::sqrt(2.0);
  double v_c = std::min(limits.v_max_mps, std::sqrt(R * a_t));  // v^2 / R <= a_max / sqrt(2)
  if (heading_follows) {
    v_c = std::min(v_c, limits.omega_max_radps * R);
    a_t = std::min(a_t, limits.alpha_max_radps2 * R);
  }
  seg.profile = TrapezoidProfile(R * std::abs(sweep_rad), v_c, a_t);
  const double theta = seg.angle0_rad + sweep_rad;
  x_end_ = Eigen::Vector3d(p_centre_world_m.x() + R * std::cos(theta),
                           p_centre_world_m.y() + R * std::sin(theta),
                           x_end_.z() + (heading_follows ? sweep_rad : 0.0));
  push(seg, seg.profile.duration_s());
  return *this;
}

Path& Path::square(double side_m, const MotionLimits& limits) {
  if (!std::isfinite(side_m) || !(side_m > 0))
    throw std::invalid_argument(fmt::format("Path::square: side must be > 0, got {}", side_m));
  const Eigen::Vector2d p0 = x_end_.head<2>();
  line(p0 + Eigen::Vector2d(side_m, 0), limits);
  line(p0 + Eigen::Vector2d(side_m, side_m), limits);
  line(p0 + Eigen::Vector2d(0, side_m), limits);
  return line(p0, limits);
}

Path& Path::wait(double duration_s) {
  if (!std::isfinite(duration_s) || !(duration_s > 0))
    throw std::invalid_argument(
        fmt::format("Path::wait: duration must be > 0, got {}", duration_s));
  Segment seg;
  seg.kind = Kind::kWait;
  seg.x0 = x_end_;
  push(seg, duration_s);
  return *this;
}

ReferenceSample Path::sample(double t_s) const {
  if (!std::isfinite(t_s) || t_s < 0)
    throw std::invalid_argument(
        fmt::format("Path::sample: t_s must be finite and >= 0, got {}", t_s));
  ReferenceSample out;
  if (segments_.empty() || t_s >= duration_s()) {
    out.x_world = x_end_;
    return out;
  }
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                             [](double t, const Segment& s) { return t < s.t_start_s; });
  const Segment& seg = *(it - 1);
  const double t_local = t_s - seg.t_start_s;
  double s, v, a;
  switch (seg.kind) {
    case Kind::kWait:
      out.x_world = seg.x0;
      break;
    case Kind::kMove:
      seg.profile.evaluate(t_local, s, v, a);
      out.x_world = seg.x0 + s * seg.delta;
      out.xd_world = v * seg.delta;
      out.xdd_world = a * seg.delta;
      break;
    case Kind::kArc: {
      seg.profile.evaluate(t_local, s, v, a);
      const double R = seg.radius_m, dir = seg.direction;
      const double theta = seg.angle0_rad + dir * s / R;
      const Eigen::Vector2d radial(std::cos(theta), std::sin(theta));
      const Eigen::Vector2d tangent(-radial.y(), radial.x());
      out.x_world.head<2>() = seg.centre + R * radial;
      out.xd_world.head<2>() = dir * v * tangent;
      out.xdd_world.head<2>() = dir * a * tangent - (v * v / R) * radial;
      const double k = seg.heading_follows ? dir / R : 0.0;
      out.x_world.z() = seg.x0.z() + k * s;
      out.xd_world.z() = k * v;
      out.xdd_world.z() = k * a;
      break;
    }
  }
  return out;
}

MotionLimits paperLimits() { return MotionLimits{0.1, 0.5, 1.0, 2.0}; }

Path paperExp1(double speed_mps, double accel_mps2) {
  MotionLimits limits = paperLimits();
  limits.v_max_mps = speed_mps;
  limits.a_max_mps2 = accel_mps2;
  Path path(Eigen::Vector3d::Zero());
  path.moveTo(Eigen::Vector3d(0, 0.4, 0), limits);
  return path;
}

Path paperExp2(const MotionLimits& limits) {
  Path path(Eigen::Vector3d::Zero());
  path.moveTo(Eigen::Vector3d(0.4, 0.4, 0), limits);
  return path;
}

Path pathFromSpec(std::string_view spec, const Eigen::Vector3d& x0, const MotionLimits& limits) {
  const size_t colon = spec.find(':');
  const std::string_view kind = spec.substr(0, colon), args = colon == spec.npos ? "" : spec.substr(colon + 1);
  auto fail = [&](const std::string& why) {
    return std::invalid_argument(fmt::format("path \"{}\": {} (square:SIDE, line:DX,DY, spin:DEG, paper-exp1, paper-exp2)",
                                             spec, why));
  };
  std::vector<double> values;
  for (size_t pos = 0; colon != spec.npos;) {
    const size_t comma = args.find(',', pos);
    const std::string_view token = args.substr(pos, comma == args.npos ? args.npos : comma - pos);
    double v = 0;
    const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
    if (r.ec != std::errc() || r.ptr != token.data() + token.size() || !std::isfinite(v))
      throw fail(fmt::format("not a finite number: \"{}\"", token));
    values.push_back(v);
    if (comma == args.npos) break;
    pos = comma + 1;
  }
  auto want = [&](size_t n) {
    if (values.size() != n) throw fail(fmt::format("{} takes {} number{}", kind, n, n == 1 ? "" : "s"));
  };
  Path path(x0);
  path.wait(0.5);
  try {
    if (kind == "square") {
      want(1);
      path.square(values[0], limits);
    } else if (kind == "line") {
      want(2);
      path.line(x0.head<2>() + Eigen::Vector2d(values[0], values[1]), limits);
    } else if (kind == "spin") {
      want(1);
      path.spin(values[0] * std::numbers::pi / 180.0, limits);
    } else if (kind == "paper-exp1" || kind == "paper-exp2") {
      want(0);
      path.line(x0.head<2>() + (kind == "paper-exp1" ? Eigen::Vector2d(0, 0.4) : Eigen::Vector2d(0.4, 0.4)), limits);
    } else {
      throw fail("unknown kind");
    }
  } catch (const std::invalid_argument& e) {
    if (std::string_view(e.what()).starts_with("path \"")) throw;
    throw fail(e.what());
  }
  return path.wait(0.5);
}

}  // namespace omniloc::controller
