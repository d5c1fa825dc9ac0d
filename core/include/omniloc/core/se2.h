#pragma once
// SE(2) Lie group, templated on the scalar (double or ceres::Jet; Ceres is not included: with
// `using std::sin; sin(x)` argument-dependent lookup finds ceres::sin for Jets).
//
// A pose T_a_b = (x, y, phi) maps b-coordinates into a: p_a = R(phi) p_b + (x, y). Headings are
// not wrapped by compose (trajectories keep them unwrapped); log wraps to [-pi, pi].
// A tangent xi = (u, v, a) is a constant body twist over unit time (m, m, rad):
//   exp(xi) = (V(a) [u v]^T, a),  V(a) = [S(a), -C(a); C(a), S(a)],
//   S(a) = sin(a) / a,  C(a) = (1 - cos(a)) / a,  V^-1 = V^T / (S^2 + C^2),
//   log(T) = (V(phi)^-1 [x y]^T, phi),
//   Ad(T) = [R(phi), [y, -x]^T; 0 0 1], so T exp(xi) T^-1 = exp(Ad(T) xi).
//
// S and C by their Maclaurin series for a^2 < kSeriesMaxA2 = 1e-2, truncated after the a^8
// (S) and a^9 (C) terms. The series alternate with decreasing terms, so the first omitted term
// bounds the truncation: a^10 / 11! < 2.6e-18 relative to S and 2 a^10 / 12! < 4.2e-19
// relative to C, with the derivatives' series (to a^9 and a^8) below 5.8e-19 and 4.6e-18:
// all below 2^-53 = 1.1e-16: below the threshold the series is exact to rounding, while the
// closed form's 1 - cos(a) cancels (relative error of C up to 2^-53 / (a^2 / 2)). Above it the
// closed form, as the arc integrator always had it (its results are unchanged); C there is
// within 2.2e-14 relative at a = 0.1, falling as 1 / a^2.

#include <cmath>
#include <numbers>
#include <type_traits>

#include <Eigen/Core>

namespace omniloc::se2 {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3 = Eigen::Matrix<T, 3, 3>;

// T_a_b as (x, y, phi).
template <typename T>
struct Pose {
  T x, y, phi;
};

inline constexpr double kSeriesMaxA2 = 1e-2;  // series for a^2 below (bound in the header comment)

// The value part of a double or a (nested) ceres::Jet: branches decide on it.
template <typename T>
double scalarPart(const T& v) {
  if constexpr (std::is_arithmetic_v<T>) return static_cast<double>(v);
  else return scalarPart(v.a);
}

// Angle wrapped to [-pi, pi], exactly (identity inside the range; a Jet keeps its derivative).
template <typename T>
T wrapToPi(const T& a) {
  if constexpr (std::is_arithmetic_v<T>) {
    return std::remainder(a, 2.0 * std::numbers::pi);
  } else {
    const double n = std::round(scalarPart(a) / (2.0 * std::numbers::pi));
    return n == 0.0 ? a : a - n * (2.0 * std::numbers::pi);
  }
}

// S(a), C(a) by their series (valid for a^2 < kSeriesMaxA2). Branch-free, no divisions
// (vectorisable in hot loops).
template <typename T>
[[gnu::always_inline]] inline void vSeries(const T& a, T& S, T& C) {
  constexpr double k6 = 1.0 / 6, k20 = 1.0 / 20, k42 = 1.0 / 42, k72 = 1.0 / 72;
  constexpr double k12 = 1.0 / 12, k30 = 1.0 / 30, k56 = 1.0 / 56, k90 = 1.0 / 90;
  const T a2 = a * a;
  S = 1.0 - a2 * k6 * (1.0 - a2 * k20 * (1.0 - a2 * k42 * (1.0 - a2 * k72)));
  C = 0.5 * a * (1.0 - a2 * k12 * (1.0 - a2 * k30 * (1.0 - a2 * k56 * (1.0 - a2 * k90))));
}

// S(a), C(a) in closed form (a != 0).
template <typename T>
inline void vClosedForm(const T& a, T& S, T& C) {
  using std::cos;
  using std::sin;
  S = sin(a) / a;
  C = (1.0 - cos(a)) / a;
}

// S(a), C(a) of V(a): the series below the threshold, the closed form above.
template <typename T>
[[gnu::always_inline]] inline void vTerms(const T& a, T& S, T& C) {
  const double a_d = scalarPart(a);
  if (a_d * a_d < kSeriesMaxA2) vSeries(a, S, C);
  else vClosedForm(a, S, C);
}

// S, C and their derivatives dS/da, dC/da (same threshold).
template <typename T>
inline void vTerms(const T& a, T& S, T& C, T& dS, T& dC) {
  const double a_d = scalarPart(a);
  if (a_d * a_d < kSeriesMaxA2) {
    vSeries(a, S, C);
    const T a2 = a * a;
    dS = -a * (1.0 / 3) * (1.0 - a2 * (1.0 / 10) * (1.0 - a2 * (1.0 / 28) * (1.0 - a2 * (1.0 / 54) * (1.0 - a2 * (1.0 / 88)))));
    dC = 0.5 * (1.0 - a2 * (1.0 / 4) * (1.0 - a2 * (1.0 / 18) * (1.0 - a2 * (1.0 / 40) * (1.0 - a2 * (1.0 / 70)))));
  } else {
    using std::cos;
    using std::sin;
    const T sa = sin(a), ca = cos(a);
    S = sa / a;
    C = (1.0 - ca) / a;
    dS = (a * ca - sa) / (a * a);
    dC = (a * sa - (1.0 - ca)) / (a * a);
  }
}

template <typename T>
Pose<T> identity() {
  return {T(0.0), T(0.0), T(0.0)};
}

template <typename T>
Pose<T> exp(const Vector3<T>& xi) {
  T S, C;
  vTerms(xi(2), S, C);
  return {S * xi(0) - C * xi(1), C * xi(0) + S * xi(1), xi(2)};
}

// log(T_a_b) with the heading wrapped to [-pi, pi].
template <typename T>
Vector3<T> log(const Pose<T>& T_a_b) {
  const T a = wrapToPi(T_a_b.phi);
  T S, C;
  vTerms(a, S, C);
  const T det = S * S + C * C;
  return {(S * T_a_b.x + C * T_a_b.y) / det, (-C * T_a_b.x + S * T_a_b.y) / det, a};
}

// T_a_c = T_a_b * T_b_c.
template <typename T>
Pose<T> compose(const Pose<T>& T_a_b, const Pose<T>& T_b_c) {
  using std::cos;
  using std::sin;
  const T c = cos(T_a_b.phi), s = sin(T_a_b.phi);
  return {T_a_b.x + (c * T_b_c.x - s * T_b_c.y), T_a_b.y + (s * T_b_c.x + c * T_b_c.y), T_a_b.phi + T_b_c.phi};
}

// T_b_a = T_a_b^-1.
template <typename T>
Pose<T> inverse(const Pose<T>& T_a_b) {
  using std::cos;
  using std::sin;
  const T c = cos(T_a_b.phi), s = sin(T_a_b.phi);
  return {-(c * T_a_b.x + s * T_a_b.y), -(-s * T_a_b.x + c * T_a_b.y), -T_a_b.phi};
}

// T_b_c = T_a_b^-1 * T_a_c, the translation rotated after the difference (no cancellation
// against the inverse's translation); heading difference unwrapped.
template <typename T>
Pose<T> between(const Pose<T>& T_a_b, const Pose<T>& T_a_c) {
  using std::cos;
  using std::sin;
  const T c = cos(T_a_b.phi), s = sin(T_a_b.phi);
  const T dx = T_a_c.x - T_a_b.x, dy = T_a_c.y - T_a_b.y;
  return {c * dx + s * dy, -s * dx + c * dy, T_a_c.phi - T_a_b.phi};
}

// Ad(T_a_b): twists in b to twists in a.
template <typename T>
Matrix3<T> adjoint(const Pose<T>& T_a_b) {
  using std::cos;
  using std::sin;
  const T c = cos(T_a_b.phi), s = sin(T_a_b.phi);
  Matrix3<T> Ad;
  Ad << c, -s, T_a_b.y, s, c, -T_a_b.x, T(0.0), T(0.0), T(1.0);
  return Ad;
}

// Jacobians of out = T_a_b * exp(xi) in coordinates (x, y, phi): J_out_pose = d(out)/d(x, y, phi)
// of T_a_b, J_out_xi = d(out)/d(u, v, a).
template <typename T>
void composeExpJacobians(const Pose<T>& T_a_b, const Vector3<T>& xi, Matrix3<T>& J_out_pose, Matrix3<T>& J_out_xi) {
  using std::cos;
  using std::sin;
  const T &u = xi(0), &v = xi(1);
  T S, C, dS, dC;
  vTerms(xi(2), S, C, dS, dC);
  const T bx = S * u - C * v, by = C * u + S * v;
  const T c = cos(T_a_b.phi), s = sin(T_a_b.phi);
  J_out_pose << T(1.0), T(0.0), -(s * bx + c * by), T(0.0), T(1.0), c * bx - s * by, T(0.0), T(0.0), T(1.0);
  // d(b)/d(u, v, a), then rotated by R(phi).
  const T bxa = dS * u - dC * v, bya = dC * u + dS * v;
  J_out_xi << c * S - s * C, -c * C - s * S, c * bxa - s * bya,
              s * S + c * C, -s * C + c * S, s * bxa + c * bya,
              T(0.0), T(0.0), T(1.0);
}

}  // namespace omniloc::se2
