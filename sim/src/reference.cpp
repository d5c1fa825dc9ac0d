#include <omniloc/sim/reference.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace omniloc::sim {
namespace {
constexpr double kSpinLever_m = 0.25;

// Trapezoid (or triangle) duration for a path of `length`.
double trapezoidDuration(double length, double v, double a) {
  if (length <= 0) return 0;
  if (length < v * v / a) return 2.0 * std::sqrt(length / a);
  return length / v + v / a;
}
}  // namespace

Reference::Reference(const Eigen::Vector3d& start_world) : start_(start_world), end_(start_world) {}

void Reference::profile(const Segment& s, double tau, double& pos, double& vel) {
  const double D = s.length, a = s.a_max;
  const double v = std::min(s.v_max, std::sqrt(D * a));
  const double ta = v / a, T = s.duration_s;
  tau = std::clamp(tau, 0.0, T);
  if (tau < ta) {
    pos = 0.5 * a * tau * tau;
    vel = a * tau;
  } else if (tau > T - ta) {
    const double r = T - tau;
    pos = D - 0.5 * a * r * r;
    vel = a * r;
  } else {
    pos = 0.5 * a * ta * ta + v * (tau - ta);
    vel = v;
  }
}

void Reference::lineTo(const Eigen::Vector3d& goal, double v_max, double a_max) {
  if (!(v_max > 0) || !(a_max > 0)) throw std::invalid_argument("Reference::lineTo: v_max and a_max must be positive");
  Segment s{};
  s.kind = Segment::Kind::kLine;
  s.t0_s = duration();
  s.start = end_;
  s.delta = goal - end_;
  s.length = std::hypot(s.delta.x(), s.delta.y(), kSpinLever_m * s.delta.z());
  s.v_max = v_max;
  s.a_max = a_max;
  s.duration_s = trapezoidDuration(s.length, v_max, a_max);
  segments_.push_back(s);
  end_ = goal;
}

void Reference::arc(const Eigen::Vector2d& centre, double sweep, double heading_gain, double v_max, double a_max) {
  if (!(v_max > 0) || !(a_max > 0)) throw std::invalid_argument("Reference::arc: v_max and a_max must be positive");
  Segment s{};
  s.kind = Segment::Kind::kArc;
  s.t0_s = duration();
  s.start = end_;
  s.centre = centre;
  const Eigen::Vector2d rel = end_.head<2>() - centre;
  s.radius = rel.norm();
  s.angle0 = std::atan2(rel.y(), rel.x());
  s.sweep = sweep;
  s.heading_gain = heading_gain;
  s.length = s.radius * std::abs(sweep);
  s.v_max = v_max;
  s.a_max = a_max;
  s.duration_s = trapezoidDuration(s.length, v_max, a_max);
  segments_.push_back(s);
  const double ang = s.angle0 + sweep;
  end_ = Eigen::Vector3d(centre.x() + s.radius * std::cos(ang), centre.y() + s.radius * std::sin(ang),
                         end_.z() + heading_gain * sweep);
}

void Reference::hold(double duration_s) {
  Segment s{};
  s.kind = Segment::Kind::kHold;
  s.t0_s = duration();
  s.start = end_;
  s.duration_s = duration_s;
  segments_.push_back(s);
}

double Reference::duration() const {
  return segments_.empty() ? 0.0 : segments_.back().t0_s + segments_.back().duration_s;
}

ReferenceState Reference::at(double t) const {
  ReferenceState out;
  out.pose_world = end_;
  for (const Segment& s : segments_) {
    if (t >= s.t0_s + s.duration_s) continue;
    const double tau = t - s.t0_s;
    if (s.kind == Segment::Kind::kHold || s.length <= 0) {
      out.pose_world = s.start;
      return out;
    }
    double pos, vel;
    profile(s, tau, pos, vel);
    if (s.kind == Segment::Kind::kLine) {
      out.pose_world = s.start + (pos / s.length) * s.delta;
      out.rate_world = (vel / s.length) * s.delta;
    } else {
      const double sign = s.sweep >= 0 ? 1.0 : -1.0;
      const double ang = s.angle0 + sign * pos / s.radius, dang = sign * vel / s.radius;
      out.pose_world = Eigen::Vector3d(s.centre.x() + s.radius * std::cos(ang), s.centre.y() + s.radius * std::sin(ang),
                                       s.start.z() + s.heading_gain * (ang - s.angle0));
      out.rate_world = Eigen::Vector3d(-s.radius * std::sin(ang) * dang, s.radius * std::cos(ang) * dang,
                                       s.heading_gain * dang);
    }
    return out;
  }
  return out;
}

}  // namespace omniloc::sim
