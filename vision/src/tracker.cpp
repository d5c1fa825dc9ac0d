#include <omniloc/vision/tracker.h>

#include <omniloc/vision/cramer_rao.h>
#include <omniloc/core/se2.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <Eigen/LU>
#include <cmath>
#include <stdexcept>
#include <tuple>

namespace omniloc::vision {
namespace {

// 99.99 % quantiles of chi2 with 1 and 3 degrees of freedom (2 and 3 LEDs).
constexpr double kChi2Gate1 = 15.137;
constexpr double kChi2Gate3 = 21.108;

}  // namespace

struct LedTracker::Hypothesis {
  PoseFit fit;
  std::array<const Spot*, 3> spots{nullptr, nullptr, nullptr};
  int count = 0;
  double motion = 0;  // deviation from the prediction / its bound (<= 1; 0 without track)
};

LedTracker::LedTracker(const data::CameraModel& camera, const data::Platform& platform,
                       const TrackerOptions& options)
    : camera_(camera, platform.led_height_m), options_(options) {
  if (!platform.led_positions_body_m) throw std::invalid_argument("LedTracker: platform has no led_positions");
  leds_body_m_ = *platform.led_positions_body_m;
}

std::optional<Eigen::Matrix3d> LedTracker::poseBoundOf(const TrackResult& r, double full_scale_dn) const {
  std::array<Eigen::Matrix2d, 3> C;
  for (size_t led = 0; led < 3; ++led) {
    if (!r.led_used[led]) continue;
    const Spot& s = r.led_spot[led];
    if (!(s.sigma_px > 0)) return std::nullopt;  // a centroid fit has no spot model
    // The fit is point-sampled; the image integrates over the pixel (variance + 1/12 px^2).
    const double s2 = s.sigma_px * s.sigma_px, s2_true = std::max(s2 - 1.0 / 12, 0.25 * s2);
    const SpotImageModel m{s.amplitude * s2 / s2_true, std::sqrt(s2_true), s.background, std::max(s.noise, 0.3),
                           full_scale_dn};
    const std::optional<Eigen::Matrix2d> b = spotCentreBound(m, s.centre_px);
    if (!b) return std::nullopt;
    C[led] = *b;
  }
  return poseBound(camera_, leds_body_m_, r.T_world_body, C, r.led_used);
}

mrpt::math::TPose2D LedTracker::predict(double t_s) const {
  const double dt = t_s - last_t_s_;
  if (!have_velocity_) return last_pose_;
  return {last_pose_.x + velocity_.x() * dt, last_pose_.y + velocity_.y() * dt,
          se2::wrapToPi(last_pose_.phi + velocity_.z() * dt)};
}

// Bounds on |position| [m] and |heading| [rad] of the deviation from predict(t_s).
static std::pair<double, double> motionBounds(const TrackerOptions& o, bool have_velocity,
                                              double dt, double prev_dt) {
  if (!have_velocity) return {o.max_speed_mps * dt, o.max_yaw_rate_radps * dt};
  const double k = 0.5 * dt * (dt + prev_dt);
  return {std::min(o.max_accel_mps2 * k, 2 * o.max_speed_mps * dt),
          std::min(o.max_yaw_accel_radps2 * k, 2 * o.max_yaw_rate_radps * dt)};
}

double LedTracker::motionScore(const PoseFit& fit, double t_s) const {
  const double dt = t_s - last_t_s_;
  const auto [bound_m, bound_rad] = motionBounds(options_, have_velocity_, dt, prev_dt_s_);
  const mrpt::math::TPose2D pred = predict(t_s);
  // Noise of the prediction: last pose, and the velocity from the last two poses.
  const double lever = have_velocity_ ? 1 + 2 * dt / prev_dt_s_ : 1;
  const double s = options_.gate_sigmas;
  const double margin_m = s * std::sqrt(lever * lever * last_cov_.topLeftCorner<2, 2>().trace() +
                                        fit.covariance.topLeftCorner<2, 2>().trace()) +
                          s * options_.led_model_sigma_m;
  const double margin_rad = s * std::sqrt(lever * lever * last_cov_(2, 2) + fit.covariance(2, 2)) +
                            s * options_.led_model_sigma_m / leds_body_m_.rowwise().norm().maxCoeff();
  const double dp = std::hypot(fit.T_world_body.x - pred.x, fit.T_world_body.y - pred.y);
  const double dphi = std::abs(se2::wrapToPi(fit.T_world_body.phi - pred.phi));
  return std::max(dp / (bound_m + margin_m), dphi / (bound_rad + margin_rad));
}

std::optional<LedTracker::Hypothesis> LedTracker::evaluate(const std::array<const Spot*, 3>& a,
                                                           double t_s) const {
  if (have_flux_) {
    // Flux change of each spot against its LED's history, relative to the common change.
    std::vector<double> q;
    for (size_t led = 0; led < 3; ++led)
      if (a[led] && a[led]->sigma_px > 0) q.push_back(a[led]->amplitude * a[led]->sigma_px * a[led]->sigma_px / flux_[led]);
    double g = gain_;
    if (q.size() == 3) {
      std::vector<double> sorted = q;
      std::sort(sorted.begin(), sorted.end());
      g = sorted[1];
    }
    for (double x : q)
      if (std::abs(std::log(x / g)) > std::log(options_.flux_tolerance)) return std::nullopt;
  }
  std::vector<LedObservation> obs;
  for (int led = 0; led < 3; ++led) {
    const Spot* s = a[static_cast<size_t>(led)];
    if (!s) continue;
    Eigen::Matrix2d J;
    const std::optional<Eigen::Vector2d> q = camera_.pixelToPlane(s->centre_px, &J);
    if (!q) return std::nullopt;
    obs.push_back({led, *q, J * s->covariance_px2 * J.transpose(), camera_.model().rowTimeOffset(s->centre_px.y())});
  }
  const bool fresh = track_valid_ && t_s - last_t_s_ <= options_.max_coast_s;
  // Rolling shutter: the platform's rates at the frame time, from the last pose and this fit
  // (their mean over the frame interval), iterated from the last velocity; none without a track.
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  const bool rolling = camera_.model().rolling_shutter_readout_s > 0 && fresh;
  if (rolling && have_velocity_) v_world = velocity_;
  auto rates = [&](const PoseFit& f) -> Eigen::Vector3d {
    const double dt = t_s - last_t_s_;
    const Eigen::Vector3d mean = Eigen::Vector3d(f.T_world_body.x - last_pose_.x, f.T_world_body.y - last_pose_.y,
                                                 se2::wrapToPi(f.T_world_body.phi - last_pose_.phi)) / dt;
    if (!have_velocity_) return mean;
    // mean holds at t - dt / 2 and velocity_ at t_last - prev_dt / 2: extrapolated to t.
    return mean + (mean - velocity_) * (dt / (dt + prev_dt_s_));
  };
  std::optional<PoseFit> gate = fitPose(leds_body_m_, obs, options_.led_model_sigma_m, v_world);
  for (int it = 0; rolling && gate && it < 2; ++it)
    gate = fitPose(leds_body_m_, obs, options_.led_model_sigma_m, v_world = rates(*gate));
  if (!gate || gate->chi2 > (obs.size() == 3 ? kChi2Gate3 : kChi2Gate1)) return std::nullopt;
  if (obs.size() < 3 && !fresh) return std::nullopt;
  std::optional<PoseFit> fit = fitPose(leds_body_m_, obs, 0.0, v_world);
  if (!fit) return std::nullopt;
  const double motion = fresh ? motionScore(*fit, t_s) : 0.0;
  if (motion > 1) return std::nullopt;
  return Hypothesis{*fit, a, static_cast<int>(obs.size()), motion};
}

std::optional<TrackResult> LedTracker::choose(std::vector<Hypothesis>& hyps, bool allow_two,
                                              std::string& reason) const {
  int best_count = 0;
  for (const Hypothesis& h : hyps) best_count = std::max(best_count, h.count);
  if (best_count < 3 && !(allow_two && best_count == 2)) {
    reason = best_count == 0 ? "no LED triangle or pair fits" : "only two LEDs and no fresh track";
    return std::nullopt;
  }
  // Best: closest to the prediction with a track, else smallest chi2.
  const Hypothesis* best = nullptr;
  for (const Hypothesis& h : hyps)
    if (h.count == best_count &&
        (!best || std::tie(h.motion, h.fit.chi2) < std::tie(best->motion, best->fit.chi2)))
      best = &h;
  // Every other passing hypothesis with as many LEDs must agree with the best one, or be
  // ambiguity_ratio times farther from the predicted motion.
  const double s = options_.gate_sigmas;
  for (const Hypothesis& h : hyps) {
    if (h.count != best_count || &h == best) continue;
    const double tol_m = s * std::sqrt(h.fit.covariance.topLeftCorner<2, 2>().trace() +
                                       best->fit.covariance.topLeftCorner<2, 2>().trace()) +
                         s * options_.led_model_sigma_m;
    if (std::hypot(h.fit.T_world_body.x - best->fit.T_world_body.x,
                   h.fit.T_world_body.y - best->fit.T_world_body.y) > tol_m &&
        !(h.motion > options_.ambiguity_ratio * best->motion)) {
      reason = "ambiguous: two LED assignments fit";
      return std::nullopt;
    }
  }
  TrackResult r;
  r.status = best_count == 3 ? TrackStatus::kThreeLeds : TrackStatus::kTwoLeds;
  r.T_world_body = best->fit.T_world_body;
  r.covariance = best->fit.covariance;
  for (size_t led = 0; led < 3; ++led)
    if (const Spot* sp = best->spots[led]) {
      r.led_used[led] = true;
      r.led_px[led] = sp->centre_px;
      r.led_flux[led] = sp->amplitude * sp->sigma_px * sp->sigma_px;
      r.led_spot[led] = *sp;
    }
  return r;
}

std::optional<TrackResult> LedTracker::trackWindows(const cv::Mat& frame, double t_s) {
  if (!track_valid_) return std::nullopt;
  const double dt = t_s - last_t_s_;
  if (dt > options_.max_coast_s) return std::nullopt;
  const auto [bound_m, bound_rad] = motionBounds(options_, have_velocity_, dt, prev_dt_s_);
  const double lever_m = leds_body_m_.rowwise().norm().maxCoeff();
  const double bound_px = (bound_m + lever_m * bound_rad) / camera_.metresPerPixel();
  const int half = options_.window_half_px + static_cast<int>(std::ceil(1.2 * bound_px));
  if (half > options_.max_window_half_px) return std::nullopt;
  const mrpt::math::TPose2D pred = predict(t_s);
  const Eigen::Rotation2Dd R(pred.phi);
  std::array<std::vector<Spot>, 3> spots;
  for (int led = 0; led < 3; ++led) {
    const Eigen::Vector2d q = Eigen::Vector2d(pred.x, pred.y) + R * leds_body_m_.row(led).transpose();
    const std::optional<Eigen::Vector2d> px = camera_.planeToPixel(q);
    if (!px) continue;
    auto& s = spots[static_cast<size_t>(led)];
    s = detectSpotsNear(frame, *px, half, options_.detector);
    if (s.size() > 3) s.resize(3);
  }
  std::vector<Hypothesis> hyps;
  auto same = [](const Spot* a, const Spot* b) {
    return a && b && (a->centre_px - b->centre_px).norm() < 1.0;
  };
  const int n0 = static_cast<int>(spots[0].size()), n1 = static_cast<int>(spots[1].size()),
            n2 = static_cast<int>(spots[2].size());
  for (int i = -1; i < n0; ++i)
    for (int j = -1; j < n1; ++j)
      for (int k = -1; k < n2; ++k) {
        const std::array<const Spot*, 3> a{i < 0 ? nullptr : &spots[0][static_cast<size_t>(i)],
                                           j < 0 ? nullptr : &spots[1][static_cast<size_t>(j)],
                                           k < 0 ? nullptr : &spots[2][static_cast<size_t>(k)]};
        if ((i >= 0) + (j >= 0) + (k >= 0) < 2) continue;
        if (same(a[0], a[1]) || same(a[0], a[2]) || same(a[1], a[2])) continue;
        if (auto h = evaluate(a, t_s)) hyps.push_back(*h);
      }
  std::string reason;
  std::optional<TrackResult> r = choose(hyps, true, reason);
  // A pose from two LEDs in the windows while the third may be elsewhere: accept (the third
  // window found nothing that fits); nothing at all: let the full search try.
  return r;
}

std::optional<TrackResult> LedTracker::fullSearch(const cv::Mat& frame, double t_s, std::string& reason) {
  const std::vector<Spot> spots = detectSpots(frame, options_.detector);
  const size_t n = spots.size();
  std::vector<Eigen::Vector2d> q(n);
  std::vector<double> var(n, -1);  // trace of Cov(q); -1 = off the plane
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix2d J;
    if (auto p = camera_.pixelToPlane(spots[i].centre_px, &J)) {
      q[i] = *p;
      var[i] = (J * spots[i].covariance_px2 * J.transpose()).trace();
    }
  }
  const double s = options_.gate_sigmas, m2 = options_.led_model_sigma_m * options_.led_model_sigma_m;
  auto side = [&](int a, int b) { return (leds_body_m_.row(a) - leds_body_m_.row(b)).norm(); };
  const double d01 = side(0, 1), d02 = side(0, 2), d12 = side(1, 2);
  auto pairFits = [&](size_t a, size_t b, double d) {
    return var[a] >= 0 && var[b] >= 0 && a != b &&
           std::abs((q[a] - q[b]).norm() - d) <= s * std::sqrt(var[a] + var[b] + 2 * m2);
  };
  std::vector<Hypothesis> hyps;
  for (size_t a = 0; a < n; ++a)
    for (size_t b = 0; b < n; ++b) {
      if (!pairFits(a, b, d01)) continue;
      for (size_t c = 0; c < n; ++c)
        if (pairFits(a, c, d02) && pairFits(b, c, d12))
          if (auto h = evaluate({&spots[a], &spots[b], &spots[c]}, t_s)) hyps.push_back(*h);
    }
  const bool fresh = track_valid_ && t_s - last_t_s_ <= options_.max_coast_s;
  bool have_three = false;
  for (const Hypothesis& h : hyps) have_three = have_three || h.count == 3;
  if (!have_three && fresh) {
    const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (const auto& pr : pairs)
      for (size_t a = 0; a < n; ++a)
        for (size_t b = 0; b < n; ++b)
          if (pairFits(a, b, side(pr[0], pr[1]))) {
            std::array<const Spot*, 3> as{nullptr, nullptr, nullptr};
            as[static_cast<size_t>(pr[0])] = &spots[a];
            as[static_cast<size_t>(pr[1])] = &spots[b];
            if (auto h = evaluate(as, t_s)) hyps.push_back(*h);
          }
  }
  std::optional<TrackResult> r = choose(hyps, fresh, reason);
  if (!r && spots.size() < 2) reason = "fewer than two bright spots";
  return r;
}

void LedTracker::update(const TrackResult& r, double t_s) {
  if (!r.has_pose()) {
    if (track_valid_ && t_s - last_t_s_ > options_.max_coast_s) reset();
    return;
  }
  const double dt = t_s - last_t_s_;
  if (track_valid_ && dt > 0 && dt <= options_.max_coast_s) {
    velocity_ = Eigen::Vector3d(r.T_world_body.x - last_pose_.x, r.T_world_body.y - last_pose_.y,
                                se2::wrapToPi(r.T_world_body.phi - last_pose_.phi)) / dt;
    have_velocity_ = true;
    prev_dt_s_ = dt;
  } else {
    have_velocity_ = false;
  }
  if (r.status == TrackStatus::kThreeLeds && r.led_flux[0] > 0) {
    if (!have_flux_) {
      flux_ = r.led_flux, gain_ = 1, have_flux_ = true;
    } else {
      std::array<double, 3> q;
      for (size_t i = 0; i < 3; ++i) q[i] = r.led_flux[i] / flux_[i];
      std::sort(q.begin(), q.end());
      gain_ = q[1];
      for (size_t i = 0; i < 3; ++i) flux_[i] = 0.9 * flux_[i] + 0.1 * r.led_flux[i];
    }
  }
  if (r.status == TrackStatus::kTwoLeds) {
    // Common change from the two LEDs seen (their fluxes passed the check above).
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < 3; ++i)
      if (r.led_used[i] && have_flux_) sum += std::log(r.led_flux[i] / flux_[i]), ++n;
    if (n == 2) gain_ = std::exp(sum / 2);
  }
  track_valid_ = true;
  last_t_s_ = t_s;
  last_pose_ = r.T_world_body;
  last_cov_ = r.covariance;
}

TrackResult LedTracker::track(const cv::Mat& frame, double t_s) {
  if (track_valid_ && !(t_s > last_t_s_)) throw std::invalid_argument("LedTracker: time not increasing");
  std::optional<TrackResult> r = trackWindows(frame, t_s);
  std::string reason;
  bool full = false;
  if (!r) {
    full = true;
    r = fullSearch(frame, t_s, reason);
  }
  TrackResult out = r.value_or(TrackResult{});
  out.full_search = full;
  if (!r) out.reason = reason;
  if (options_.cramer_rao && out.has_pose()) out.pose_bound = poseBoundOf(out, frame.depth() == CV_16U ? 65535.0 / 256 : 255.0);
  update(out, t_s);
  return out;
}

}  // namespace omniloc::vision
