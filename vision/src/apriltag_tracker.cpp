#include <omniloc/vision/apriltag_tracker.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag.h>
#include <tag36h11.h>
}

namespace omniloc::vision {
namespace {

// 99.99 % quantile of chi2 with 5 degrees of freedom (four corners, three pose parameters).
constexpr double kChi2Gate5 = 25.745;

// libapriltag's corners p[0..3] are the tag image's bottom-left, bottom-right, top-right and
// top-left black-border corners (measured: AprilTag.CornerOrderMatchesCornersBody), i.e. the
// tag frame's (-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2): cornersBody's order.
constexpr std::array<int, 4> kCornerOfBody{0, 1, 2, 3};

// The 8-bit gray image libapriltag sees (a view of `frame` when it already is one).
cv::Mat gray8(const cv::Mat& frame) {
  if ((frame.depth() != CV_8U && frame.depth() != CV_16U) || (frame.channels() != 1 && frame.channels() != 3))
    throw std::invalid_argument("AprilTagDetector: frame must be 8- or 16-bit with 1 or 3 channels");
  cv::Mat g = frame;
  if (g.channels() == 3) cv::cvtColor(g, g, cv::COLOR_BGR2GRAY);
  if (g.depth() == CV_16U) g.convertTo(g, CV_8U, 1.0 / 256);
  return g;
}

// Bilinear sample of an 8-bit gray image (inside, at least one pixel from the border).
double sample(const cv::Mat& g, const Eigen::Vector2d& p) {
  const int c = static_cast<int>(std::floor(p.x())), r = static_cast<int>(std::floor(p.y()));
  const double a = p.x() - c, b = p.y() - r;
  const uint8_t* r0 = g.ptr<uint8_t>(r);
  const uint8_t* r1 = g.ptr<uint8_t>(r + 1);
  return (1 - b) * ((1 - a) * r0[c] + a * r0[c + 1]) + b * ((1 - a) * r1[c] + a * r1[c + 1]);
}

}  // namespace

bool refineTagCorners(const cv::Mat& g, std::array<Eigen::Vector2d, 4>& corners) {
  // One line per edge of the black border's outer square, through its edge points: along the
  // normal of each sample point, the centroid of the profile's differences (the edge's blurred
  // step differentiated: a Gaussian whose bin-centre mean is the edge to ~exp(-2 pi^2 s^2)).
  std::array<Eigen::Vector3d, 4> lines;  // (a, b, c): a x + b y = c, (a, b) unit
  double cell_px = 0;
  for (size_t i = 0; i < 4; ++i) cell_px += (corners[(i + 1) % 4] - corners[i]).norm() / 32;
  const int half = std::min(3, static_cast<int>(std::floor(0.6 * cell_px)));  // inside the black border and quiet zone
  if (half < 2) return false;
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = corners[i], b = corners[(i + 1) % 4];
    const double length = (b - a).norm();
    const Eigen::Vector2d dir = (b - a) / length, normal(-dir.y(), dir.x());
    std::vector<Eigen::Vector2d> points;
    for (double s = half + 1.0; s <= length - half - 1.0; s += 0.5) {
      const Eigen::Vector2d p = a + s * dir;
      double sum_d = 0, sum_kd = 0, prev = 0;
      bool inside = true;
      for (int k = -half; k <= half && inside; ++k) {
        const Eigen::Vector2d q = p + k * normal;
        inside = q.x() >= 1 && q.y() >= 1 && q.x() < g.cols - 2 && q.y() < g.rows - 2;
        if (!inside) break;
        const double v = sample(g, q);
        if (k > -half) sum_d += v - prev, sum_kd += (k - 0.5) * (v - prev);
        prev = v;
      }
      if (!inside || std::abs(sum_d) < 20) continue;  // off the frame or no edge there
      points.push_back(p + (sum_kd / sum_d) * normal);
    }
    // Total least squares, then once more without the points beyond 3 robust sigmas (a bright
    // spot on the quiet zone, a reflection).
    for (int pass = 0; pass < 2; ++pass) {
      if (points.size() < 4) return false;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& p : points) mean += p / static_cast<double>(points.size());
      Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
      for (const Eigen::Vector2d& p : points) scatter += (p - mean) * (p - mean).transpose();
      // The line's normal: the scatter's eigenvector of the smaller eigenvalue.
      const double t = 0.5 * std::atan2(2 * scatter(0, 1), scatter(0, 0) - scatter(1, 1));
      const Eigen::Vector2d n(-std::sin(t), std::cos(t));
      lines[i] = Eigen::Vector3d(n.x(), n.y(), n.dot(mean));
      std::vector<double> residual;
      for (const Eigen::Vector2d& p : points) residual.push_back(std::abs(n.dot(p) - lines[i].z()));
      std::vector<double> sorted = residual;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
      const double limit = std::max(0.1, 3 * 1.4826 * sorted[sorted.size() / 2]);
      std::vector<Eigen::Vector2d> kept;
      for (size_t k = 0; k < points.size(); ++k)
        if (residual[k] <= limit) kept.push_back(points[k]);
      if (kept.size() == points.size()) break;
      points = std::move(kept);
    }
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector3d& l0 = lines[(i + 3) % 4];
    const Eigen::Vector3d& l1 = lines[i];
    const double det = l0.x() * l1.y() - l0.y() * l1.x();
    if (std::abs(det) < 1e-3) return false;
    refined[i] = Eigen::Vector2d((l0.z() * l1.y() - l0.y() * l1.z()) / det, (l0.x() * l1.z() - l0.z() * l1.x()) / det);
    if ((refined[i] - corners[i]).norm() > 1.5) return false;  // not the edges libapriltag found
  }
  corners = refined;
  return true;
}

struct AprilTagDetector::Impl {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

AprilTagDetector::AprilTagDetector(const AprilTagOptions& options) : impl_(std::make_unique<Impl>()), refine_(options.refine_corners) {
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  if (!impl_->family || !impl_->detector) throw std::runtime_error("libapriltag: cannot create the detector");
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, std::max(options.max_hamming, 0));
  impl_->detector->nthreads = 1;
  impl_->detector->quad_decimate = static_cast<float>(options.quad_decimate);
  impl_->detector->refine_edges = true;
}

AprilTagDetector::~AprilTagDetector() = default;

std::vector<AprilTagDetection> AprilTagDetector::detect(const cv::Mat& frame, const cv::Rect& window) {
  const cv::Rect w = window.empty() ? cv::Rect(0, 0, frame.cols, frame.rows) : window & cv::Rect(0, 0, frame.cols, frame.rows);
  if (w.empty()) return {};
  cv::Mat g = gray8(frame(w));
  image_u8_t image{g.cols, g.rows, static_cast<int32_t>(g.step), g.data};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &image);
  std::vector<AprilTagDetection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(found, i, &d);
    AprilTagDetection a;
    a.id = d->id;
    a.hamming = d->hamming;
    a.decision_margin = d->decision_margin;
    for (size_t k = 0; k < 4; ++k) {
      const int p = kCornerOfBody[k];
      a.corners_px[k] = Eigen::Vector2d(d->p[p][0] - 0.5 + w.x, d->p[p][1] - 0.5 + w.y);
    }
    if (refine_) {
      std::array<Eigen::Vector2d, 4> local;
      for (size_t k = 0; k < 4; ++k) local[k] = a.corners_px[k] - Eigen::Vector2d(w.x, w.y);
      if (refineTagCorners(g, local))
        for (size_t k = 0; k < 4; ++k) a.corners_px[k] = local[k] + Eigen::Vector2d(w.x, w.y);
    }
    out.push_back(a);
  }
  apriltag_detections_destroy(found);
  return out;
}

AprilTagTracker::AprilTagTracker(const data::CameraModel& camera, const data::Platform& platform,
                                 const TrackerOptions& options)
    : camera_(camera, platform.led_height_m),
      tag_(platform.apriltag ? *platform.apriltag : data::AprilTagMarker{}),
      options_(options.apriltag),
      limits_(options),
      detector_(options.apriltag) {
  if (!platform.apriltag) throw std::invalid_argument("AprilTagTracker: platform has no apriltag entry");
  if (tag_.family != "tag36h11") throw std::invalid_argument("AprilTagTracker: only tag36h11 is supported");
  corners_body_m_ = tag_.cornersBody();
}

cv::Rect AprilTagTracker::window(const cv::Size& frame, double t_s) const {
  const double dt = t_s - last_pose_t_s_;
  if (!have_pose_ || dt > limits_.max_coast_s) return {};
  // The tag with its quiet zone (one cell of the 8 inside the black border's outer edge).
  const double half_m = 0.5 * tag_.size_m * 10.0 / 8.0;
  const double motion_m = limits_.max_speed_mps * dt + std::sqrt(2.0) * half_m * std::min(limits_.max_yaw_rate_radps * dt, M_PI);
  const double c = std::cos(last_pose_.phi), s = std::sin(last_pose_.phi);
  const Eigen::Vector2d centre(last_pose_.x + c * tag_.centre_body_m.x() - s * tag_.centre_body_m.y(),
                               last_pose_.y + s * tag_.centre_body_m.x() + c * tag_.centre_body_m.y());
  const double reach_m = std::sqrt(2.0) * half_m + motion_m;
  double c0 = frame.width, c1 = 0, r0 = frame.height, r1 = 0;
  for (const double u : {-reach_m, reach_m})
    for (const double v : {-reach_m, reach_m}) {
      const std::optional<Eigen::Vector2d> px = camera_.planeToPixel(centre + Eigen::Vector2d(u, v));
      if (!px) return {};
      c0 = std::min(c0, px->x()), c1 = std::max(c1, px->x()), r0 = std::min(r0, px->y()), r1 = std::max(r1, px->y());
    }
  constexpr int kMarginPx = 8;  // edge refinement and decoding need some pixels around the tag
  const cv::Rect w = cv::Rect(cv::Point(static_cast<int>(std::floor(c0)) - kMarginPx, static_cast<int>(std::floor(r0)) - kMarginPx),
                              cv::Point(static_cast<int>(std::ceil(c1)) + kMarginPx, static_cast<int>(std::ceil(r1)) + kMarginPx)) &
                     cv::Rect(0, 0, frame.width, frame.height);
  if (w.area() > frame.area() / 2) return {};  // as costly as the full frame
  return w;
}

TrackResult AprilTagTracker::track(const cv::Mat& frame, double t_s) {
  if (have_last_ && !(t_s > last_t_s_)) throw std::invalid_argument("AprilTagTracker: time not increasing");
  have_last_ = true;
  last_t_s_ = t_s;
  const cv::Rect w = window(frame.size(), t_s);
  TrackResult r;
  if (!w.empty()) r = fromDetections(detector_.detect(frame, w));
  if (!r.has_pose()) {
    r = fromDetections(detector_.detect(frame));
    r.full_search = true;
  }
  if (r.has_pose()) {
    have_pose_ = true;
    last_pose_t_s_ = t_s;
    last_pose_ = r.T_world_body;
  } else if (have_pose_ && t_s - last_pose_t_s_ > limits_.max_coast_s) {
    have_pose_ = false;
  }
  return r;
}

TrackResult AprilTagTracker::fromDetections(const std::vector<AprilTagDetection>& found) const {
  TrackResult r;
  const AprilTagDetection* best = nullptr;
  int weak = 0, duplicates = 0;
  for (const AprilTagDetection& d : found) {
    if (d.id != tag_.id) continue;
    if (d.hamming > options_.max_hamming || d.decision_margin < options_.min_decision_margin) {
      ++weak;
      continue;
    }
    if (best) ++duplicates;
    if (!best || d.decision_margin > best->decision_margin) best = &d;
  }
  if (!best) {
    r.reason = weak ? fmt::format("tag {} only weakly decoded (hamming > {} or decision margin < {})", tag_.id,
                                  options_.max_hamming, options_.min_decision_margin)
                    : fmt::format("tag {} not found ({} other tags)", tag_.id, found.size());
    return r;
  }
  if (duplicates) {
    r.reason = fmt::format("tag {} seen {} times", tag_.id, duplicates + 1);
    return r;
  }
  std::vector<LedObservation> obs;
  const double s2 = options_.corner_sigma_px * options_.corner_sigma_px;
  for (int k = 0; k < 4; ++k) {
    Eigen::Matrix2d J;
    const std::optional<Eigen::Vector2d> q = camera_.pixelToPlane(best->corners_px[static_cast<size_t>(k)], &J);
    if (!q) {
      r.reason = "a tag corner does not reach the marker plane";
      return r;
    }
    obs.push_back({k, *q, s2 * J * J.transpose()});
  }
  const std::optional<PoseFit> gate = fitPose(corners_body_m_, obs, options_.model_sigma_m);
  if (!gate || gate->chi2 > kChi2Gate5) {
    r.reason = gate ? fmt::format("tag corners do not fit the tag's size (chi2 {:.1f})", gate->chi2) : "tag fit failed";
    return r;
  }
  const std::optional<PoseFit> fit = fitPose(corners_body_m_, obs, 0.0);
  if (!fit) {
    r.reason = "tag fit failed";
    return r;
  }
  r.status = TrackStatus::kAprilTag;
  r.T_world_body = fit->T_world_body;
  r.covariance = fit->covariance;
  r.marker_corners_px.assign(best->corners_px.begin(), best->corners_px.end());
  r.marker_id = best->id;
  r.marker_decision_margin = best->decision_margin;
  return r;
}

}  // namespace omniloc::vision
