#pragma once
// Bright-spot detection with sub-pixel centres on 8- or 16-bit, gray or BGR frames.
//
// Pixels: OpenCV convention, pixel (c, r) is centred at (u, v) = (c, r). Intensities are
// reported on the 8-bit DN scale (16-bit frames divided by 256; BGR frames: the brightest
// channel). A candidate is a local maximum above background + max(min_snr * noise, min_contrast
// * (brightest - background)) where background and noise are the median and a MAD-clipped RMS
// of a sparse sample of ~2000 pixels (full search) or of the window's border
// (tracking mode). The full search reads every scan_step-th row.
// Centre: least-squares fit of b + A exp(-|p - c|^2 / (2 s^2)) over a (2 fit_half + 1)^2 window
// (Levenberg-Marquardt from the background-subtracted centroid); its covariance is the fit's
// (J^T J)^-1 scaled by the residual variance, i.e. the expected pixel noise of the centre.
// Clipped pixels (within censor_margin_dn of the frame's full scale: 255, or 65535 / 256 on the
// 8-bit scale for 16-bit frames) are censored: they only say "at least full scale less the
// margin" and add a residual only while the model is below that level (the zero-noise limit of
// the Tobit likelihood of cramer_rao.h); deep in saturation the centre comes from the flanks.
// The margin absorbs what lossy video (JPEG ringing) does to a clipped plateau.

#include <Eigen/Core>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace omniloc::vision {

enum class CentreMethod { kGaussianFit, kCentroid };

// Brightest channel of a 3-channel 8- or 16-bit frame, same depth: what the detector and the
// tracker see of a BGR frame (they give the same results on it as on the frame itself).
cv::Mat brightestChannel(const cv::Mat& frame);

struct Spot {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_px2 = Eigen::Matrix2d::Identity();  // of centre_px
  double amplitude = 0;   // fitted peak above background [DN]
  double sigma_px = 0;    // fitted spot sigma
  double background = 0;  // [DN]
  double noise = 0;       // residual RMS of the fit [DN]
};

struct DetectorOptions {
  CentreMethod method = CentreMethod::kGaussianFit;
  double min_snr = 8.0;        // peak above background, in noise sigmas
  double min_contrast = 0.0;   // and in fractions of the brightest peak's contrast (full search; 0 = off)
  int fit_half = 3;            // fit window half size [px]
  int scan_step = 2;           // full search reads every scan_step-th row and column
  int max_spots = 24;          // brightest candidates kept by a full search
  double max_sigma_px = 6.0;   // fits wider than this (or below 0.3 px) are rejected
  bool censor_clipped = true;  // clipped pixels as censored (false: taken at face value)
  double censor_margin_dn = 8; // censored from full scale less this (JPEG ringing moves clipped pixels)
};

struct DetectorStats {
  double background = 0, noise = 0, threshold = 0;  // of the last full search [DN]
};

// Full-frame search: every spot, brightest first.
std::vector<Spot> detectSpots(const cv::Mat& frame, const DetectorOptions& options = {},
                              DetectorStats* stats = nullptr);

// Tracking mode: spots inside the square window of half size radius_px around centre_px only.
std::vector<Spot> detectSpotsNear(const cv::Mat& frame, const Eigen::Vector2d& centre_px,
                                  int radius_px, const DetectorOptions& options = {});

// Sub-pixel centre of the spot whose brightest pixel is (c, r) of gray_f32 (CV_32FC1, DN on
// the 8-bit scale; a frame or a patch of it, the result in its coordinates); false when the
// window leaves the image, the fit fails or its centre leaves the window.
// full_scale_dn: the clip level of gray_f32 (0 = nothing is clipped).
bool refineSpot(const cv::Mat& gray_f32, int c, int r, double background,
                const DetectorOptions& options, Spot& spot, double full_scale_dn = 0);

}  // namespace omniloc::vision
