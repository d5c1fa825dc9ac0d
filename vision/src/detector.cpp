#include <omniloc/vision/detector.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/core.hpp>

namespace omniloc::vision {

cv::Mat brightestChannel(const cv::Mat& frame) {
  cv::Mat ch[3], out;
  cv::split(frame, ch);  // OpenCV's vectorised split and max: 0.12 ms per 640x480 frame (a scalar loop: 0.56)
  cv::max(ch[0], ch[1], out);
  cv::max(out, ch[2], out);
  return out;
}

namespace {

void checkFrame(const cv::Mat& frame) {
  if (frame.empty()) throw std::invalid_argument("detectSpots: empty frame");
  if ((frame.depth() != CV_8U && frame.depth() != CV_16U) ||
      (frame.channels() != 1 && frame.channels() != 3))
    throw std::invalid_argument("detectSpots: frame must be 8- or 16-bit with 1 or 3 channels");
}

double dnScale(const cv::Mat& frame) { return frame.depth() == CV_16U ? 1.0 / 256 : 1.0; }
// The clip level on the 8-bit DN scale.
double fullScale(const cv::Mat& frame) { return frame.depth() == CV_16U ? 65535.0 / 256 : 255.0; }

// Censored pixels (at or above full scale less the margin, within 1e-3 DN; 8-bit: 255, 16-bit:
// 65535 / 256) say only "at least the level"; 1e300 when censoring is off.
double censorThreshold(const DetectorOptions& o, double full_scale_dn) {
  return o.censor_clipped && full_scale_dn > 0 ? full_scale_dn - o.censor_margin_dn - 1e-3 : 1e300;
}

// Median and noise sigma of a sample [DN]: RMS about the median of the values within
// max(4 * 1.4826 * MAD, 3 DN) of it (robust to spots, exact for integer-quantised noise).
std::pair<double, double> robustLevel(std::vector<float>& v) {
  if (v.empty()) return {0, 0};
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  const double median = v[m];
  thread_local std::vector<float> dev;
  dev.resize(v.size());
  for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - static_cast<float>(median));
  std::nth_element(dev.begin(), dev.begin() + static_cast<long>(m), dev.end());
  const double clip = std::max(4 * 1.4826 * dev[m], 3.0);
  double s2 = 0;
  int count = 0;
  for (float x : v)
    if (std::abs(x - median) <= clip) s2 += (x - median) * (x - median), ++count;
  return {median, std::sqrt(s2 / std::max(1, count))};
}

// Single-channel float patch of the frame [DN, 8-bit scale] (brightest channel for BGR).
cv::Mat grayPatch(const cv::Mat& frame, const cv::Rect& rect) {
  cv::Mat roi = frame(rect), f;
  if (roi.channels() == 3) roi = brightestChannel(roi);
  roi.convertTo(f, CV_32F, dnScale(frame));
  return f;
}

// Steepest ascent over 8-neighbours from (c, r) to a local maximum (typed single channel).
template <typename T>
cv::Point climb(const cv::Mat& img, cv::Point p) {
  for (int steps = 0; steps < 64; ++steps) {
    cv::Point best = p;
    T best_v = img.at<T>(p);
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        const cv::Point q(p.x + dc, p.y + dr);
        if (q.x < 0 || q.y < 0 || q.x >= img.cols || q.y >= img.rows) continue;
        if (img.at<T>(q) > best_v) best_v = img.at<T>(q), best = q;
      }
    if (best == p) return p;
    p = best;
  }
  return p;
}

template <typename T>
std::vector<std::pair<double, cv::Point>> scanPeaks(const cv::Mat& img, double threshold_raw,
                                                    int step, int merge_px) {
  std::vector<std::pair<double, cv::Point>> peaks;
  const T thr = static_cast<T>(std::min<double>(std::numeric_limits<T>::max(), std::floor(threshold_raw)));
  for (int r = 0; r < img.rows; r += step) {
    const T* row = img.ptr<T>(r);
    T row_max = 0;
    for (int c = 0; c < img.cols; ++c) row_max = std::max(row_max, row[c]);  // vectorised
    if (row_max <= thr) continue;
    for (int c = 0; c < img.cols; ++c) {
      if (row[c] <= thr) continue;
      bool known = false;
      for (const auto& pk : peaks)
        if (std::abs(pk.second.x - c) <= merge_px && std::abs(pk.second.y - r) <= merge_px) {
          known = true;
          break;
        }
      if (known) continue;
      const cv::Point p = climb<T>(img, {c, r});
      bool dup = false;
      for (const auto& pk : peaks) dup = dup || pk.second == p;
      if (!dup) peaks.emplace_back(static_cast<double>(img.at<T>(p)), p);
      if (peaks.size() > 4096) return peaks;  // pathological frame; caller keeps the brightest
    }
  }
  return peaks;
}

// Keeps peaks (sorted brightest first) farther than merge_px (Chebyshev) from a brighter one.
template <typename V>
void suppressNonMaxima(std::vector<std::pair<V, cv::Point>>& peaks, int merge_px) {
  std::vector<std::pair<V, cv::Point>> kept;
  for (const auto& p : peaks) {
    bool near = false;
    for (const auto& k : kept)
      near = near || (std::abs(k.second.x - p.second.x) <= merge_px && std::abs(k.second.y - p.second.y) <= merge_px);
    if (!near) kept.push_back(p);
  }
  peaks.swap(kept);
}

}  // namespace

namespace {
bool fitSpot(const cv::Mat& g, int c, int r, double background, const DetectorOptions& o, Spot& spot,
             double full_scale_dn, bool recentre);
}  // namespace

bool refineSpot(const cv::Mat& g, int c, int r, double background, const DetectorOptions& o,
                Spot& spot, double full_scale_dn) {
  return fitSpot(g, c, r, background, o, spot, full_scale_dn, true);
}

namespace {
bool fitSpot(const cv::Mat& g, int c, int r, double background, const DetectorOptions& o, Spot& spot,
             double full_scale_dn, bool recentre) {
  const int h = o.fit_half;
  if (c - h < 0 || r - h < 0 || c + h >= g.cols || r + h >= g.rows) return false;
  const int n = (2 * h + 1) * (2 * h + 1);
  thread_local std::vector<double> I;
  I.resize(static_cast<size_t>(n));
  double sw = 0, su = 0, sv = 0, peak = -1e300;
  for (int dr = -h, k = 0; dr <= h; ++dr)
    for (int dc = -h; dc <= h; ++dc, ++k) {
      const double v = g.at<float>(r + dr, c + dc);
      I[static_cast<size_t>(k)] = v;
      peak = std::max(peak, v);
      const double w = std::max(0.0, v - background);
      sw += w, su += w * dc, sv += w * dr;
    }
  if (!(sw > 0)) return false;
  double u = su / sw, v = sv / sw;
  const double level = full_scale_dn - o.censor_margin_dn;
  const double clip = censorThreshold(o, full_scale_dn);
  const bool censored = peak >= clip;
  // A clipped plateau's first maximum is its top-left pixel: centre the window on the spot.
  if (recentre && censored && (std::abs(u) >= 1 || std::abs(v) >= 1)) {
    const int dc = static_cast<int>(std::lround(u)), dr = static_cast<int>(std::lround(v));
    Spot s;
    if (c + dc - h >= 0 && r + dr - h >= 0 && c + dc + h < g.cols && r + dr + h < g.rows &&
        fitSpot(g, c + dc, r + dr, background, o, s, full_scale_dn, false)) {
      spot = s;
      return true;
    }
  }
  if (o.method == CentreMethod::kCentroid) {
    // var(u) = noise^2 sum (c - u)^2 / (sum w)^2 per axis; noise from the window's top and
    // bottom rows.
    double s2 = 0;
    for (int dr = -h; dr <= h; ++dr)
      for (int dc = -h; dc <= h; ++dc) s2 += (dc - u) * (dc - u) + (dr - v) * (dr - v);
    std::vector<float> border;
    for (int k = 0; k < 2 * h + 1; ++k) {
      border.push_back(static_cast<float>(I[static_cast<size_t>(k)]));
      border.push_back(static_cast<float>(I[static_cast<size_t>(n - 1 - k)]));
    }
    const double noise = std::max(robustLevel(border).second, 0.3);
    spot.centre_px = Eigen::Vector2d(c + u, r + v);
    spot.covariance_px2 = Eigen::Matrix2d::Identity() * (noise * noise * s2 / 2 / (sw * sw));
    spot.amplitude = peak - background;
    spot.sigma_px = 0;  // not estimated
    spot.background = background;
    spot.noise = noise;
    return true;
  }
  // Levenberg-Marquardt on theta = (u, v, A, s, b).
  Eigen::Matrix<double, 5, 1> th(u, v, peak - background, 1.3, background);
  auto cost = [&](const Eigen::Matrix<double, 5, 1>& t, Eigen::Matrix<double, 5, 5>* JtJ,
                  Eigen::Matrix<double, 5, 1>* Jtr, int* count = nullptr) {
    const double inv2s2 = 1.0 / (2 * t[3] * t[3]);
    double ssr = 0;
    if (JtJ) JtJ->setZero(), Jtr->setZero();
    for (int dr = -h, k = 0; dr <= h; ++dr) {
      const double dy = dr - t[1];
      const double ey = std::exp(-dy * dy * inv2s2);
      for (int dc = -h; dc <= h; ++dc, ++k) {
        const double dx = dc - t[0];
        const double e = std::exp(-dx * dx * inv2s2) * ey;
        const double model = t[4] + t[2] * e;
        const bool at_level = censored && I[static_cast<size_t>(k)] >= clip;
        if (at_level && model >= level) continue;  // "at least the level"
        const double res = model - (at_level ? level : I[static_cast<size_t>(k)]);
        ssr += res * res;
        if (count) ++*count;
        if (!JtJ) continue;
        const double Ae = t[2] * e;
        Eigen::Matrix<double, 5, 1> j;
        j << Ae * dx * 2 * inv2s2, Ae * dy * 2 * inv2s2, e,
            Ae * (dx * dx + dy * dy) / (t[3] * t[3] * t[3]), 1.0;
        JtJ->selfadjointView<Eigen::Lower>().rankUpdate(j);
        *Jtr += j * res;
      }
    }
    if (JtJ) *JtJ = JtJ->selfadjointView<Eigen::Lower>();
    return ssr;
  };
  Eigen::Matrix<double, 5, 5> JtJ;
  Eigen::Matrix<double, 5, 1> Jtr;
  int active = 0;  // pixels with a residual at th (censored ones at or above the model carry none)
  double ssr = cost(th, &JtJ, &Jtr, &active), lambda = 1e-3;
  for (int it = 0; it < 30; ++it) {
    Eigen::Matrix<double, 5, 5> A = JtJ;
    A.diagonal() *= 1 + lambda;
    const Eigen::Matrix<double, 5, 1> step = A.ldlt().solve(-Jtr);
    const Eigen::Matrix<double, 5, 1> cand = th + step;
    const double ssr_c = (cand[3] > 0.2) ? cost(cand, nullptr, nullptr) : 1e300;
    if (ssr_c < ssr) {
      th = cand;
      active = 0;
      ssr = cost(th, &JtJ, &Jtr, &active);
      lambda = std::max(lambda / 10, 1e-9);
      if (step.head<2>().norm() < 1e-6) break;
    } else {
      lambda *= 10;
      if (lambda > 1e8) break;
    }
  }
  if (!(std::abs(th[0]) <= h && std::abs(th[1]) <= h && th[2] > 0 && th[3] > 0.3 &&
        th[3] < o.max_sigma_px))
    return false;
  if (active <= 5) return false;
  const double sigma2 = ssr / (active - 5);
  const Eigen::Matrix<double, 5, 5> cov = JtJ.inverse() * sigma2;
  spot.centre_px = Eigen::Vector2d(c + th[0], r + th[1]);
  spot.covariance_px2 = cov.topLeftCorner<2, 2>();
  spot.amplitude = th[2];
  spot.sigma_px = th[3];
  spot.background = th[4];
  spot.noise = std::sqrt(sigma2);
  return spot.covariance_px2.allFinite();
}
}  // namespace

std::vector<Spot> detectSpots(const cv::Mat& frame_in, const DetectorOptions& o,
                              DetectorStats* stats) {
  checkFrame(frame_in);
  const cv::Mat frame = frame_in.channels() == 3 ? brightestChannel(frame_in) : frame_in;
  const double scale = dnScale(frame);
  // Background and noise from a sparse sample of about 2000 pixels (every 12th row and
  // column of a 640x480 frame).
  thread_local std::vector<float> sample;
  sample.clear();
  const int step = std::clamp(static_cast<int>(std::sqrt(frame.rows * frame.cols / 2000.0)), 1, 12);
  for (int r = step / 2; r < frame.rows; r += step) {
    if (frame.depth() == CV_8U) {
      const uint8_t* row = frame.ptr<uint8_t>(r);
      for (int c = step / 2; c < frame.cols; c += step) sample.push_back(static_cast<float>(row[c]));
    } else {
      const uint16_t* row = frame.ptr<uint16_t>(r);
      for (int c = step / 2; c < frame.cols; c += step) sample.push_back(static_cast<float>(row[c] * scale));
    }
  }
  const auto [background, noise_raw] = robustLevel(sample);
  const double noise = std::max(noise_raw, 0.5);  // quantisation floor [DN]
  const double threshold = background + o.min_snr * noise;
  const int merge = 2 * o.fit_half;
  auto peaks = frame.depth() == CV_8U
                   ? scanPeaks<uint8_t>(frame, threshold, o.scan_step, merge)
                   : scanPeaks<uint16_t>(frame, threshold / scale, o.scan_step, merge);
  if (stats) *stats = {background, noise, threshold};
  std::sort(peaks.begin(), peaks.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  suppressNonMaxima(peaks, merge);
  if (!peaks.empty() && o.min_contrast > 0) {
    const double floor = background + o.min_contrast * (peaks.front().first * scale - background);
    while (!peaks.empty() && peaks.back().first * scale < floor) peaks.pop_back();
  }
  if (peaks.size() > static_cast<size_t>(o.max_spots)) peaks.resize(static_cast<size_t>(o.max_spots));
  std::vector<Spot> spots;
  const int h = o.fit_half;
  const double full = fullScale(frame);
  for (const auto& [value, p] : peaks) {
    const cv::Rect rect(p.x - h, p.y - h, 2 * h + 1, 2 * h + 1);
    if ((rect & cv::Rect(0, 0, frame.cols, frame.rows)) != rect) continue;  // touches the edge
    Spot s;
    // A clipped peak gets a margin of h around its window, for refineSpot's re-centring.
    const cv::Rect wide(rect.x - h, rect.y - h, rect.width + 2 * h, rect.height + 2 * h);
    if (value * scale >= censorThreshold(o, full) && (wide & cv::Rect(0, 0, frame.cols, frame.rows)) == wide) {
      if (!refineSpot(grayPatch(frame, wide), 2 * h, 2 * h, background, o, s, full)) continue;
      s.centre_px += Eigen::Vector2d(wide.x, wide.y);
    } else {
      if (!refineSpot(grayPatch(frame, rect), h, h, background, o, s, full)) continue;
      s.centre_px += Eigen::Vector2d(rect.x, rect.y);
    }
    spots.push_back(s);
  }
  return spots;
}

std::vector<Spot> detectSpotsNear(const cv::Mat& frame, const Eigen::Vector2d& centre_px,
                                  int radius_px, const DetectorOptions& o) {
  checkFrame(frame);
  const int cx = static_cast<int>(std::lround(centre_px.x())), cy = static_cast<int>(std::lround(centre_px.y()));
  const cv::Rect rect = cv::Rect(cx - radius_px, cy - radius_px, 2 * radius_px + 1, 2 * radius_px + 1) &
                        cv::Rect(0, 0, frame.cols, frame.rows);
  std::vector<Spot> spots;
  const int h = o.fit_half;
  if (rect.width < 2 * h + 3 || rect.height < 2 * h + 3) return spots;
  const cv::Mat g = grayPatch(frame, rect);
  std::vector<float> border;
  for (int c = 0; c < g.cols; ++c) border.push_back(g.at<float>(0, c)), border.push_back(g.at<float>(g.rows - 1, c));
  for (int r = 1; r + 1 < g.rows; ++r) border.push_back(g.at<float>(r, 0)), border.push_back(g.at<float>(r, g.cols - 1));
  const auto [background, noise_raw] = robustLevel(border);
  const double threshold = background + o.min_snr * std::max(noise_raw, 0.5);
  std::vector<std::pair<float, cv::Point>> peaks;
  for (int r = h; r < g.rows - h; ++r) {
    const float* row = g.ptr<float>(r);
    for (int c = h; c < g.cols - h; ++c) {
      const float v = row[c];
      if (v <= threshold) continue;
      // strict local maximum (ties broken towards the top-left)
      bool is_max = true;
      for (int dr = -1; dr <= 1 && is_max; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!dr && !dc) continue;
          const float q = g.at<float>(r + dr, c + dc);
          if (q > v || (q == v && (dr < 0 || (dr == 0 && dc < 0)))) { is_max = false; break; }
        }
      if (is_max) peaks.emplace_back(v, cv::Point(c, r));
    }
  }
  std::sort(peaks.begin(), peaks.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  suppressNonMaxima(peaks, 2 * h);
  for (const auto& [value, p] : peaks) {
    Spot s;
    if (!refineSpot(g, p.x, p.y, background, o, s, fullScale(frame))) continue;
    s.centre_px += Eigen::Vector2d(rect.x, rect.y);
    spots.push_back(s);
  }
  return spots;
}

}  // namespace omniloc::vision
