#pragma once
// Cramér-Rao bounds of the LED tracker: how well any unbiased estimator could place a spot's
// centre, and the platform pose, from the image model below (issue 16).
//
// Image model of one LED spot (render::addSpot, what the simulator draws): pixel (c, r) records
//   mu = b + F m(c - cx) m(r - cy),  F = peak 2 pi s^2,
// m(k) the mass of a unit 1-D Gaussian of sd s in [k - 1/2, k + 1/2], plus Gaussian noise of sd
// sigma_n, clipped at full_scale: a clipped pixel says only "at least full scale" (a censored
// observation). Fisher information about theta = (cx, cy, F, s, b) of one pixel (Tobit):
//   I(mu) = [Phi(z) - z phi(z) + phi(z)^2 / (1 - Phi(z))] / sigma_n^2,  z = (full_scale - mu) / sigma_n
// (1 / sigma_n^2 far below full scale, -> 0 deep in the clipped core), summed as
// I(mu_p) grad mu_p grad mu_p^T over the pixels within 5 s of the centre (grad by central
// differences). The centre's bound is the 2x2 block of the inverse: F, s and b unknown too.
// Pose: q_i = t + R(phi) p_i on the LED plane, Cov(q_i) = J_q_px C_i J_q_px^T with C_i the
// centre bound of LED i; CRB(x, y, phi) = (sum_i J_i^T Cov(q_i)^-1 J_i)^-1,
// J_i = d q_i / d(x, y, phi) = [I, R'(phi) p_i]. Bounds per frame; an average over frames is
// the bound of the mean squared error.

#include <omniloc/vision/led_pose.h>

#include <array>
#include <limits>
#include <optional>

#include <Eigen/Core>
#include <mrpt/math/TPose2D.h>

namespace omniloc::vision {

struct SpotImageModel {
  double peak_dn = 0;        // addSpot's peak: the unclipped maximum of a centred spot above b
  double sigma_px = 0;       // s
  double background_dn = 0;  // b
  double noise_dn = 0;       // sigma_n (> 0)
  double full_scale_dn = std::numeric_limits<double>::infinity();  // 255 for 8-bit frames
};

// Centre bound [px^2] of a spot at centre_px (its sub-pixel phase matters when s is small);
// nullopt when the Fisher information is singular.
std::optional<Eigen::Matrix2d> spotCentreBound(const SpotImageModel& model, const Eigen::Vector2d& centre_px);

// Pose bound (x [m], y [m], phi [rad]) from the centre bounds of the LEDs `used` (at least two);
// nullopt when a pixel does not reach the plane or the information is singular.
std::optional<Eigen::Matrix3d> poseBound(const PlaneCamera& camera, const Eigen::Matrix<double, 3, 2>& leds_body_m,
                                         const mrpt::math::TPose2D& T_world_body,
                                         const std::array<Eigen::Matrix2d, 3>& centre_bounds_px2,
                                         const std::array<bool, 3>& used);

}  // namespace omniloc::vision
