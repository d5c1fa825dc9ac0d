#include <omniloc/render/camera_render.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag.h>
#include <tag36h11.h>
}

namespace omniloc::render {

Eigen::Vector3d ledWorld(const data::Platform& platform, const mrpt::math::TPose2D& T_world_body,
                         int led) {
  if (!platform.led_positions_body_m) throw std::invalid_argument("ledWorld: platform has no led_positions");
  if (led < 0 || led > 2) throw std::invalid_argument("ledWorld: led must be 0, 1 or 2");
  const Eigen::Vector2d p_body = platform.led_positions_body_m->row(led).transpose();
  const double c = std::cos(T_world_body.phi), s = std::sin(T_world_body.phi);
  return {T_world_body.x + c * p_body.x() - s * p_body.y(),
          T_world_body.y + s * p_body.x() + c * p_body.y(), platform.led_height_m};
}

Eigen::Vector2d projectWorldPoint(const data::CameraModel& camera, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p_camera = camera.T_camera_world * p_world;
  if (!(p_camera.z() > 1e-9)) throw std::invalid_argument("projectWorldPoint: point behind the camera");
  const double x = p_camera.x() / p_camera.z(), y = p_camera.y() / p_camera.z();
  const auto& d = camera.distortion;  // k1 k2 p1 p2 k3
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  const Eigen::Matrix3d& K = camera.camera_matrix;
  return {K(0, 0) * xd + K(0, 1) * yd + K(0, 2), K(1, 1) * yd + K(1, 2)};
}

std::vector<mrpt::math::TPose2D> exposureSubPoses(
    const std::vector<mrpt::math::TPose2D>& path, int samples) {
  if (path.empty()) throw std::invalid_argument("renderFrame: empty T_world_body_exposure");
  if (samples < 1) throw std::invalid_argument("renderFrame: exposure_samples must be >= 1");
  if (path.size() == 1) return {path.front()};
  std::vector<mrpt::math::TPose2D> out;
  out.reserve(static_cast<size_t>(samples));
  const double segments = static_cast<double>(path.size() - 1);
  for (int k = 0; k < samples; ++k) {
    const double s = (k + 0.5) / samples * segments;
    const size_t i = std::min(static_cast<size_t>(s), path.size() - 2);
    const double a = s - static_cast<double>(i);
    const mrpt::math::TPose2D& p0 = path[i];
    const mrpt::math::TPose2D& p1 = path[i + 1];
    double dphi = std::remainder(p1.phi - p0.phi, 2 * std::numbers::pi);
    out.emplace_back(p0.x + a * (p1.x - p0.x), p0.y + a * (p1.y - p0.y), p0.phi + a * dphi);
  }
  return out;
}

// Fraction of a unit-mass 1-D Gaussian (sigma 1 / (sqrt2 k)) around mu in each pixel lo..hi.
static void pixelMass(int lo, int hi, double mu, double k, std::vector<double>& m) {
  m.resize(static_cast<size_t>(hi - lo + 1));
  double e0 = std::erf((lo - 0.5 - mu) * k);
  for (int i = lo; i <= hi; ++i) {
    const double e1 = std::erf((i + 0.5 - mu) * k);
    m[static_cast<size_t>(i - lo)] = 0.5 * (e1 - e0);
    e0 = e1;
  }
}

// An LED spot under a rolling shutter: row r integrates the spot over [t_r - E/2, t_r + E/2],
// t_r = camera.rowTimeOffset(r), with `samples` mid-sample times.
static void addRollingSpot(cv::Mat& image, const data::CameraModel& camera, const data::Platform& platform,
                           const FrameScene& scene, int led, double sigma_px, double peak, int samples) {
  auto centreAt = [&](double dt) { return projectWorldPoint(camera, ledWorld(platform, scene.T_world_body_at(dt), led)); };
  Eigen::Vector2d c = centreAt(0.0);
  for (int it = 0; it < 4; ++it) c = centreAt(camera.rowTimeOffset(c.y()));  // the spot's own row time
  const int radius = static_cast<int>(std::ceil(5.0 * sigma_px)) + 1;
  const int r0 = std::max(0, static_cast<int>(std::lround(c.y())) - radius);
  const int r1 = std::min(image.rows - 1, static_cast<int>(std::lround(c.y())) + radius);
  const double k = 1.0 / (std::numbers::sqrt2 * sigma_px);
  const double flux = peak * 2 * std::numbers::pi * sigma_px * sigma_px / samples;
  thread_local std::vector<double> mx, my;
  for (int r = r0; r <= r1; ++r) {
    float* row = image.ptr<float>(r);
    for (int s = 0; s < samples; ++s) {
      const double dt = camera.rowTimeOffset(r) + scene.exposure_s * ((s + 0.5) / samples - 0.5);
      const Eigen::Vector2d cs = centreAt(dt);
      const int c0 = std::max(0, static_cast<int>(std::lround(cs.x())) - radius);
      const int c1 = std::min(image.cols - 1, static_cast<int>(std::lround(cs.x())) + radius);
      if (c0 > c1) continue;
      pixelMass(r, r, cs.y(), k, my);
      pixelMass(c0, c1, cs.x(), k, mx);
      const double fy = flux * my[0];
      for (int col = c0; col <= c1; ++col) row[col] += static_cast<float>(fy * mx[static_cast<size_t>(col - c0)]);
    }
  }
}

void addSpot(cv::Mat& image, const Eigen::Vector2d& centre_px, double sigma_px, double peak) {
  CV_Assert(image.type() == CV_32FC1);
  const int radius = static_cast<int>(std::ceil(5.0 * sigma_px));
  const int c0 = std::max(0, static_cast<int>(std::lround(centre_px.x())) - radius);
  const int c1 = std::min(image.cols - 1, static_cast<int>(std::lround(centre_px.x())) + radius);
  const int r0 = std::max(0, static_cast<int>(std::lround(centre_px.y())) - radius);
  const int r1 = std::min(image.rows - 1, static_cast<int>(std::lround(centre_px.y())) + radius);
  if (c0 > c1 || r0 > r1) return;
  const double k = 1.0 / (std::numbers::sqrt2 * sigma_px);
  thread_local std::vector<double> mx, my;
  pixelMass(c0, c1, centre_px.x(), k, mx);
  pixelMass(r0, r1, centre_px.y(), k, my);
  const double flux = peak * 2 * std::numbers::pi * sigma_px * sigma_px;
  for (int r = r0; r <= r1; ++r) {
    float* row = image.ptr<float>(r);
    const double fy = flux * my[static_cast<size_t>(r - r0)];
    for (int c = c0; c <= c1; ++c) row[c] += static_cast<float>(fy * mx[static_cast<size_t>(c - c0)]);
  }
}

void bloom(cv::Mat& charge, double full_well_dn) {
  CV_Assert(charge.type() == CV_32FC1);
  if (!(full_well_dn > 0)) throw std::invalid_argument("bloom: full_well_dn must be > 0");
  double max_charge = 0;
  cv::minMaxLoc(charge, nullptr, &max_charge);
  if (max_charge <= full_well_dn) return;
  constexpr double kResidualDn = 1e-6;  // spilling stops when every excess is below this
  constexpr int kMaxSweeps = 100000;
  std::vector<double> q(static_cast<size_t>(charge.rows));
  for (int c = 0; c < charge.cols; ++c) {
    bool over = false;
    for (int r = 0; r < charge.rows; ++r) {
      q[static_cast<size_t>(r)] = charge.at<float>(r, c);
      over = over || q[static_cast<size_t>(r)] > full_well_dn;
    }
    if (!over) continue;
    // Gauss-Seidel sweeps, alternately down and up the column: each full pixel keeps the well
    // and passes half its excess to each vertical neighbour (past the first / last row: lost).
    const int n = charge.rows;
    for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
      bool moved = false;
      for (int i = 0; i < n; ++i) {
        const int r = (sweep % 2 == 0) ? i : n - 1 - i;
        double& qr = q[static_cast<size_t>(r)];
        if (qr <= full_well_dn + kResidualDn) continue;
        const double half = 0.5 * (qr - full_well_dn);
        qr = full_well_dn;
        if (r > 0) q[static_cast<size_t>(r - 1)] += half;
        if (r + 1 < n) q[static_cast<size_t>(r + 1)] += half;
        moved = true;
      }
      if (!moved) break;
    }
    for (int r = 0; r < n; ++r) charge.at<float>(r, c) = static_cast<float>(q[static_cast<size_t>(r)]);
  }
}

// Undistorted normalised coordinates of every pixel centre, row-major (OpenCV, run to
// convergence).
static std::vector<cv::Point2d> undistortedPixelGrid(const data::CameraModel& camera) {
  const int w = camera.image_width, h = camera.image_height;
  cv::Mat K, D;
  K = (cv::Mat_<double>(3, 3) << camera.camera_matrix(0, 0), camera.camera_matrix(0, 1),
       camera.camera_matrix(0, 2), 0, camera.camera_matrix(1, 1), camera.camera_matrix(1, 2), 0, 0, 1);
  D = (cv::Mat_<double>(1, 5) << camera.distortion[0], camera.distortion[1], camera.distortion[2],
       camera.distortion[3], camera.distortion[4]);
  std::vector<cv::Point2d> px, xn;
  px.reserve(static_cast<size_t>(w * h));
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) px.emplace_back(c, r);
  cv::undistortPoints(px, xn, K, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 30, 0));
  return xn;
}

cv::Mat vignettingGain(const data::CameraModel& camera, double strength) {
  const int w = camera.image_width, h = camera.image_height;
  const std::vector<cv::Point2d> xn = undistortedPixelGrid(camera);
  cv::Mat gain(h, w, CV_32FC1);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const cv::Point2d& x = xn[static_cast<size_t>(r * w + c)];
      const double cos2 = 1.0 / (1.0 + x.x * x.x + x.y * x.y);  // cos^2 of the field angle
      gain.at<float>(r, c) = static_cast<float>(1.0 - strength * (1.0 - cos2 * cos2));
    }
  return gain;
}

namespace {
// vignettingGain of the last camera and strength this thread rendered (undistorting every pixel
// costs about as much as rendering a few hundred frames).
const cv::Mat& cachedVignettingGain(const data::CameraModel& camera, double strength) {
  struct Cache {
    Eigen::Matrix3d K = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
    int w = 0, h = 0;
    double strength = -1;
    cv::Mat gain;
  };
  thread_local Cache cache;
  if (cache.gain.empty() || cache.K != camera.camera_matrix || cache.d != camera.distortion ||
      cache.w != camera.image_width || cache.h != camera.image_height || cache.strength != strength) {
    cache.gain = vignettingGain(camera, strength);
    cache.K = camera.camera_matrix, cache.d = camera.distortion;
    cache.w = camera.image_width, cache.h = camera.image_height, cache.strength = strength;
  }
  return cache.gain;
}
}  // namespace

cv::Mat renderFrame(const data::CameraModel& camera, const data::Platform& platform,
                    const FrameScene& scene, const CameraEffects& fx, std::mt19937& rng) {
  if (!(fx.spot_sigma_px > 0)) throw std::invalid_argument("renderFrame: spot_sigma_px must be > 0");
  if (!(fx.vignetting >= 0 && fx.vignetting <= 1)) throw std::invalid_argument("renderFrame: vignetting must be in [0, 1]");
  if (fx.blooming && !(fx.full_well_dn > 0)) throw std::invalid_argument("renderFrame: full_well_dn must be > 0");
  if (camera.image_width <= 0 || camera.image_height <= 0)
    throw std::invalid_argument("renderFrame: camera has no image size");
  const bool rolling = camera.rolling_shutter_readout_s > 0;
  if (rolling && !scene.T_world_body_at)
    throw std::invalid_argument("renderFrame: a rolling shutter camera needs FrameScene::T_world_body_at");
  const std::vector<mrpt::math::TPose2D> poses =
      exposureSubPoses(scene.T_world_body_exposure, fx.exposure_samples);
  // Reused buffers: page faults on fresh megabyte buffers cost more than the rendering.
  thread_local cv::Mat image, noise;
  image.create(camera.image_height, camera.image_width, CV_32FC1);
  image.setTo(cv::Scalar(fx.background));
  const double weight = 1.0 / static_cast<double>(poses.size());
  if (platform.marker == data::MarkerKind::kAprilTag) addAprilTag(image, camera, platform, poses, fx);
  for (int led = 0; led < 3 && platform.marker == data::MarkerKind::kLeds; ++led) {
    if (!scene.led_visible[static_cast<size_t>(led)]) continue;
    if (rolling) {
      addRollingSpot(image, camera, platform, scene, led, fx.spot_sigma_px, fx.led_peak, fx.exposure_samples);
      continue;
    }
    for (const mrpt::math::TPose2D& T_world_body : poses)
      addSpot(image, projectWorldPoint(camera, ledWorld(platform, T_world_body, led)),
              fx.spot_sigma_px, fx.led_peak * weight);
  }
  for (const Eigen::Vector3d& p : fx.reflections_world)
    addSpot(image, projectWorldPoint(camera, p), fx.spot_sigma_px, fx.reflection_peak);
  for (const Eigen::Vector3d& p : scene.distractors_world)
    addSpot(image, projectWorldPoint(camera, p), fx.spot_sigma_px, fx.distractor_peak);
  if (fx.vignetting != 0.0) cv::multiply(image, cachedVignettingGain(camera, fx.vignetting), image);
  if (fx.blooming) bloom(image, fx.full_well_dn);
  if (fx.gain != 1.0) cv::multiply(image, cv::Scalar(fx.gain), image);
  if (fx.noise_sigma > 0) {
    cv::RNG cv_rng((static_cast<uint64_t>(rng()) << 32) | rng());
    noise.create(image.size(), CV_32FC1);
    cv_rng.fill(noise, cv::RNG::NORMAL, 0.0, fx.noise_sigma);
    cv::add(image, noise, image);
  }
  cv::Mat out;
  if (fx.sixteen_bit)
    image.convertTo(out, CV_16UC1, 256.0);  // rounds and saturates
  else
    image.convertTo(out, CV_8UC1);
  if (fx.colour) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat aprilTagCells(int id) {
  static std::mutex mutex;
  static std::map<int, cv::Mat> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(id);
  if (it != cache.end()) return it->second;
  apriltag_family_t* family = tag36h11_create();
  if (id < 0 || static_cast<uint32_t>(id) >= family->ncodes) {
    tag36h11_destroy(family);
    throw std::invalid_argument("aprilTagCells: no such tag36h11 id");
  }
  image_u8_t* tag = apriltag_to_image(family, static_cast<uint32_t>(id));
  cv::Mat cells = cv::Mat(tag->height, tag->width, CV_8U, tag->buf, static_cast<size_t>(tag->stride)).clone();
  std::free(tag->buf);  // image_u8_destroy is not exported by Debian's libapriltag 3.3
  std::free(tag);
  tag36h11_destroy(family);
  return cache.emplace(id, cells).first->second;
}

void addAprilTag(cv::Mat& image, const data::CameraModel& camera, const data::Platform& platform,
                 const std::vector<mrpt::math::TPose2D>& poses, const CameraEffects& fx) {
  CV_Assert(image.type() == CV_32FC1);
  if (!platform.apriltag) throw std::invalid_argument("addAprilTag: platform has no apriltag entry");
  if (poses.empty() || fx.tag_supersample < 1) throw std::invalid_argument("addAprilTag: no sub-poses or supersample < 1");
  const data::AprilTagMarker& tag = *platform.apriltag;
  const cv::Mat cells = aprilTagCells(tag.id);
  const int n = cells.cols;                    // total width in cells (quiet zone included)
  const double cell_m = tag.size_m / (n - 2);  // the black border spans n - 2 cells
  const double half_m = 0.5 * n * cell_m, h = platform.led_height_m;
  // Tag poses in the world: T_world_tag = T_world_body * T_body_tag.
  struct TagPose {
    double x, y, c, s;
  };
  std::vector<TagPose> tag_poses;
  int c0 = image.cols, c1 = -1, r0 = image.rows, r1 = -1;
  for (const mrpt::math::TPose2D& T : poses) {
    const double cb = std::cos(T.phi), sb = std::sin(T.phi), a = T.phi + tag.yaw_rad;
    const TagPose p{T.x + cb * tag.centre_body_m.x() - sb * tag.centre_body_m.y(),
                    T.y + sb * tag.centre_body_m.x() + cb * tag.centre_body_m.y(), std::cos(a), std::sin(a)};
    tag_poses.push_back(p);
    for (const double u : {-half_m, half_m})
      for (const double v : {-half_m, half_m}) {
        const Eigen::Vector2d px = projectWorldPoint(camera, {p.x + p.c * u - p.s * v, p.y + p.s * u + p.c * v, h});
        c0 = std::min(c0, static_cast<int>(std::floor(px.x())));
        c1 = std::max(c1, static_cast<int>(std::ceil(px.x())));
        r0 = std::min(r0, static_cast<int>(std::floor(px.y())));
        r1 = std::max(r1, static_cast<int>(std::ceil(px.y())));
      }
  }
  const int margin = 2 + static_cast<int>(std::ceil(3 * fx.tag_blur_sigma_px));
  c0 = std::max(0, c0 - margin), r0 = std::max(0, r0 - margin);
  c1 = std::min(image.cols - 1, c1 + margin), r1 = std::min(image.rows - 1, r1 + margin);
  if (c0 > c1 || r0 > r1) return;
  // Undistorted normalised coordinates of the pixel centres of the box and one pixel around.
  const int w = c1 - c0 + 3, hgt = r1 - r0 + 3;
  cv::Mat K = (cv::Mat_<double>(3, 3) << camera.camera_matrix(0, 0), camera.camera_matrix(0, 1),
               camera.camera_matrix(0, 2), 0, camera.camera_matrix(1, 1), camera.camera_matrix(1, 2), 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << camera.distortion[0], camera.distortion[1], camera.distortion[2],
               camera.distortion[3], camera.distortion[4]);
  std::vector<cv::Point2d> px, xn;
  px.reserve(static_cast<size_t>(w * hgt));
  for (int r = r0 - 1; r <= r1 + 1; ++r)
    for (int c = c0 - 1; c <= c1 + 1; ++c) px.emplace_back(c, r);
  cv::undistortPoints(px, xn, K, D, cv::noArray(), cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT, 30, 0));
  auto at = [&](int c, int r) {
    const cv::Point2d& p = xn[static_cast<size_t>((r - r0 + 1) * w + (c - c0 + 1))];
    return Eigen::Vector2d(p.x, p.y);
  };
  const Eigen::Isometry3d T_world_camera = camera.T_camera_world.inverse();
  const Eigen::Matrix3d R = T_world_camera.linear();
  const Eigen::Vector3d C = T_world_camera.translation();
  const int m = fx.tag_supersample;
  const double weight = 1.0 / (m * m * static_cast<double>(tag_poses.size()));
  cv::Mat roi = image(cv::Rect(c0, r0, c1 - c0 + 1, r1 - r0 + 1));
  for (int r = r0; r <= r1; ++r) {
    float* row = image.ptr<float>(r);
    for (int c = c0; c <= c1; ++c) {
      const Eigen::Vector2d x0 = at(c, r), du = (at(c + 1, r) - at(c - 1, r)) / 2, dv = (at(c, r + 1) - at(c, r - 1)) / 2;
      double sum = 0;
      int inside = 0;
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) {
          // Stratified jittered samples (a fixed hash of pixel and sample): a regular grid would
          // quantise an edge along the pixel grid to 1 / m px in every pixel alike.
          uint64_t z = (static_cast<uint64_t>(r) << 40) ^ (static_cast<uint64_t>(c) << 16) ^ static_cast<uint64_t>(a * m + b);
          z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
          z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
          z ^= z >> 31;
          const double ja = static_cast<double>(z & 0xffffffu) / 16777216.0, jb = static_cast<double>((z >> 32) & 0xffffffu) / 16777216.0;
          const Eigen::Vector2d x = x0 + du * ((a + ja) / m - 0.5) + dv * ((b + jb) / m - 0.5);
          const Eigen::Vector3d d = R * Eigen::Vector3d(x.x(), x.y(), 1.0);
          const double s = (h - C.z()) / d.z();
          if (!(s > 0)) continue;
          const double qx = C.x() + s * d.x(), qy = C.y() + s * d.y();
          for (const TagPose& p : tag_poses) {
            const double ex = qx - p.x, ey = qy - p.y;
            const double u = p.c * ex + p.s * ey, v = -p.s * ex + p.c * ey;  // tag frame [m]
            const double col = std::floor(u / cell_m + 0.5 * n), rw = std::floor(0.5 * n - v / cell_m);
            if (col < 0 || col >= n || rw < 0 || rw >= n) continue;
            sum += cells.at<uint8_t>(static_cast<int>(rw), static_cast<int>(col)) ? fx.tag_white : fx.tag_black;
            ++inside;
          }
        }
      if (inside > 0) row[c] = static_cast<float>(row[c] * (1 - inside * weight) + sum * weight);
    }
  }
  if (fx.tag_blur_sigma_px > 0) {
    cv::Mat blurred;
    cv::GaussianBlur(roi, blurred, cv::Size(0, 0), fx.tag_blur_sigma_px, fx.tag_blur_sigma_px, cv::BORDER_REPLICATE);
    blurred.copyTo(roi);
  }
}

cv::Mat renderChessboard(const data::CameraModel& camera, const Eigen::Isometry3d& T_camera_board,
                         const BoardRender& b, std::mt19937& rng) {
  const int w = camera.image_width, h = camera.image_height;
  const std::vector<cv::Point2d> xn = undistortedPixelGrid(camera);
  auto at = [&](int c, int r) {
    c = std::clamp(c, 0, w - 1), r = std::clamp(r, 0, h - 1);
    const cv::Point2d& p = xn[static_cast<size_t>(r * w + c)];
    return Eigen::Vector2d(p.x, p.y);
  };
  const Eigen::Matrix3d R = T_camera_board.linear();
  const Eigen::Vector3d t = T_camera_board.translation(), n = R.col(2);
  const double s = b.square_m;
  auto value = [&](const Eigen::Vector2d& x) {
    const Eigen::Vector3d d(x.x(), x.y(), 1.0);
    const double depth = n.dot(t) / n.dot(d);
    if (!(depth > 0)) return b.surround;
    const Eigen::Vector3d p = R.transpose() * (depth * d - t);
    const double i = std::floor(p.x() / s), j = std::floor(p.y() / s);
    if (i < -2 || j < -2 || i > b.inner_cols || j > b.inner_rows) return b.surround;
    if (i < -1 || j < -1 || i > b.inner_cols - 1 || j > b.inner_rows - 1) return b.white;  // margin
    return (static_cast<long>(i + j) & 1) ? b.white : b.black;
  };
  cv::Mat out(h, w, CV_8U);
  std::normal_distribution<double> noise(0.0, b.noise_sigma);
  const int m = std::max(1, b.supersample);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const Eigen::Vector2d x0 = at(c, r), du = (at(c + 1, r) - at(c - 1, r)) / 2,
                            dv = (at(c, r + 1) - at(c, r - 1)) / 2;
      double sum = 0;
      for (int a = 0; a < m; ++a)
        for (int k = 0; k < m; ++k)
          sum += value(x0 + du * ((a + 0.5) / m - 0.5) + dv * ((k + 0.5) / m - 0.5));
      out.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(sum / (m * m) + (b.noise_sigma > 0 ? noise(rng) : 0.0));
    }
  return out;
}

data::CameraModel defaultCeilingCamera(double led_height_m) {
  data::CameraModel camera;
  camera.image_width = 640;
  camera.image_height = 480;
  camera.camera_matrix << 525.0, 0.0, 322.5, 0.0, 523.0, 238.0, 0.0, 0.0, 1.0;
  camera.distortion << -0.08, 0.03, 0.0005, -0.0003, 0.0;
  // Looking straight down: camera x = world x, camera y = world -y, optical axis = world -z;
  // then tilted by 3 deg about the camera x axis and 2 deg about its y axis.
  Eigen::Matrix3d R_world_camera_down;
  R_world_camera_down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const double deg = std::numbers::pi / 180;
  const Eigen::Matrix3d R_down_camera =
      (Eigen::AngleAxisd(3 * deg, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(2 * deg, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  T_world_camera.linear() = R_world_camera_down * R_down_camera;
  T_world_camera.translation() = Eigen::Vector3d(0.05, -0.03, led_height_m + 3.0);
  camera.T_camera_world = T_world_camera.inverse();
  return camera;
}

Eigen::Matrix<double, 3, 2> defaultLedPositions() {
  Eigen::Matrix<double, 3, 2> p;
  p << 0.22, 0.00, -0.08, 0.14, -0.12, -0.12;  // sides 0.331, 0.263, 0.361 m
  return p;
}

}  // namespace omniloc::render
