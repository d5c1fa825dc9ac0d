#include <omniloc/sim/plant.h>
#include <omniloc/core/se2.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace omniloc::sim {
namespace {

Eigen::Matrix2d rotation(double phi) {
  Eigen::Matrix2d R;
  R << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
  return R;
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

Eigen::Vector2d driveDirection(const data::WheelGeometry& w) {
  return {std::cos(w.drive_angle_rad), std::sin(w.drive_angle_rad)};
}

constexpr int kSolverIterations = 40;

// A clamped wheel whose slip velocity after the solve no longer opposes its impulse (P at
// +limit needs u <= 0 and vice versa) is released; returns whether one was.
bool releaseOne(const Eigen::Vector4d& u, const Eigen::Vector4d& P, const Eigen::Vector4d& limit,
                std::array<bool, kWheels>& clamped) {
  int worst = -1;
  double worst_v = 1e-12;
  for (Eigen::Index i = 0; i < kWheels; ++i) {
    if (!clamped[static_cast<size_t>(i)] || limit(i) <= 0) continue;
    const double wrong = P(i) > 0 ? u(i) : -u(i);
    if (wrong > worst_v) {
      worst_v = wrong;
      worst = static_cast<int>(i);
    }
  }
  if (worst < 0) return false;
  clamped[static_cast<size_t>(worst)] = false;
  return true;
}
constexpr double kAccelFilterTau_s = 0.02;

}  // namespace

Eigen::Vector2d PlantParams::comBody() const {
  return chassis.arm_mass_kg * chassis.arm_com_body_m / totalMass();
}

double PlantParams::comHeight() const {
  return (chassis.platform_mass_kg * chassis.platform_com_height_m +
          chassis.arm_mass_kg * chassis.arm_com_height_m) / totalMass();
}

double PlantParams::yawInertiaAboutCom() const {
  const Eigen::Vector2d c = comBody();
  return chassis.platform_yaw_inertia_kgm2 + chassis.platform_mass_kg * c.squaredNorm() +
         chassis.arm_yaw_inertia_kgm2 + chassis.arm_mass_kg * (chassis.arm_com_body_m - c).squaredNorm();
}

std::vector<data::WheelGeometry> PlantParams::trueLayout() const {
  std::vector<data::WheelGeometry> layout = data::paperLayout(1.0, half_base_m);
  for (size_t i = 0; i < kWheels; ++i) {
    layout[i].radius_m = wheels[i].radius_m;
    layout[i].drive_angle_rad += wheels[i].toe_rad;
  }
  return layout;
}

WheelArray normalLoads(const PlantParams& p, const Eigen::Vector2d& a_body_mps2) {
  const std::vector<data::WheelGeometry> layout = p.trueLayout();
  const double m = p.totalMass(), W = m * p.gravity_mps2, h = p.comHeight();
  const Eigen::Vector2d c = p.comBody();
  const Eigen::Vector3d target(W, W * c.x() - m * h * a_body_mps2.x(), W * c.y() - m * h * a_body_mps2.y());
  std::array<bool, kWheels> active{true, true, true, true};
  for (;;) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = target;
    for (int i = 0; i < kWheels; ++i) {
      if (!active[static_cast<size_t>(i)]) continue;
      const double k = p.wheels[static_cast<size_t>(i)].spring_N_per_m;
      const double hi = p.wheels[static_cast<size_t>(i)].floor_height_m;
      const Eigen::Vector3d q(1.0, layout[static_cast<size_t>(i)].p_body_m.x(), layout[static_cast<size_t>(i)].p_body_m.y());
      // N_i = k (c0 + h_i - a x_i - b y_i) = k (q . (c0, -a, -b) + h_i)
      A += k * q * q.transpose();
      rhs -= k * hi * q;
    }
    Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (lu.rank() < 3) throw std::runtime_error("normalLoads: platform tips over (fewer than 3 wheels carry load)");
    const Eigen::Vector3d plane = lu.solve(rhs);
    WheelArray N{};
    int worst = -1;
    for (int i = 0; i < kWheels; ++i) {
      if (!active[static_cast<size_t>(i)]) continue;
      const Eigen::Vector3d q(1.0, layout[static_cast<size_t>(i)].p_body_m.x(), layout[static_cast<size_t>(i)].p_body_m.y());
      N[static_cast<size_t>(i)] = p.wheels[static_cast<size_t>(i)].spring_N_per_m * (q.dot(plane) + p.wheels[static_cast<size_t>(i)].floor_height_m);
      if (N[static_cast<size_t>(i)] < 0 && (worst < 0 || N[static_cast<size_t>(i)] < N[static_cast<size_t>(worst)])) worst = i;
    }
    if (worst < 0) return N;
    active[static_cast<size_t>(worst)] = false;  // lifts off
  }
}

Plant::Plant(const PlantParams& params, const Eigen::Vector3d& T_world_body_start)
    : p_(params),
      layout_(params.trueLayout()),
      c_body_(params.comBody()),
      mass_(params.totalMass()),
      inertia_(params.yawInertiaAboutCom()) {
  T_world_body_ = T_world_body_start;
  load_N_ = normalLoads(p_, Eigen::Vector2d::Zero());
}

Eigen::Vector3d Plant::T_world_body() const { return T_world_body_; }

void Plant::setArmCom(const Eigen::Vector2d& arm_com_body_m) {
  const Eigen::Vector2d v_origin = v_com_body_ + omega_radps_ * Eigen::Vector2d(c_body_.y(), -c_body_.x());
  p_.chassis.arm_com_body_m = arm_com_body_m;
  c_body_ = p_.comBody();
  inertia_ = p_.yawInertiaAboutCom();
  v_com_body_ = v_origin - omega_radps_ * Eigen::Vector2d(c_body_.y(), -c_body_.x());
}

Eigen::Vector3d Plant::twistWorld() const {
  const Eigen::Vector2d v_origin = v_com_body_ + omega_radps_ * Eigen::Vector2d(c_body_.y(), -c_body_.x());
  const Eigen::Vector2d v = rotation(T_world_body_.z()) * v_origin;
  return {v.x(), v.y(), omega_radps_};
}

void Plant::step(double dt, const DriveArray& drive) {
  load_N_ = normalLoads(p_, a_body_filtered_);

  // Per wheel: lever arm from the COM, drive and roller directions (world), effective radius.
  std::array<Eigen::Vector2d, kWheels> rho, d, n;
  WheelArray r_eff{}, inv_J{};
  // Body-frame velocity of the COM: a constant body twist turns it with the body.
  double omega = omega_radps_;
  Eigen::Vector2d v = rotation(-omega * dt) * v_com_body_;
  const Eigen::Vector2d v_rotated = v;
  for (size_t i = 0; i < kWheels; ++i) {
    rho[i] = layout_[i].p_body_m - c_body_;
    d[i] = driveDirection(layout_[i]);
    n[i] = Eigen::Vector2d(-d[i].y(), d[i].x());
    const WheelParams& w = p_.wheels[i];
    r_eff[i] = w.radius_m * (1.0 + w.ripple * std::cos(p_.rollers * theta_rad_[i] + w.ripple_phase_rad));
  }
  // Roller drag (explicit): small viscous force along the free-roller direction.
  Eigen::Vector2d F_lat = Eigen::Vector2d::Zero();
  double M_lat = 0.0;
  for (size_t i = 0; i < kWheels; ++i) {
    const Eigen::Vector2d vc = v + omega * Eigen::Vector2d(-rho[i].y(), rho[i].x());
    double f = -p_.friction.roller_damping_Ns_per_m * vc.dot(n[i]);
    const double fmax = p_.friction.mu_kinetic * load_N_[i];
    f = std::clamp(f, -fmax, fmax);
    F_lat += f * n[i];
    M_lat += f * cross(rho[i], n[i]);
  }
  v += dt * F_lat / mass_;
  omega += dt * M_lat / inertia_;

  // Wheels: motor through the gear, gear friction; ideal wheels follow their rate.
  WheelArray rate{};
  for (size_t i = 0; i < kWheels; ++i) {
    const MotorParams& m = p_.motors[i];
    if (drive[i].mode == WheelDrive::Mode::kIdealRate) {
      rate[i] = drive[i].rate_radps;
      inv_J[i] = 0.0;
      motor_torque_Nm_[i] = 0.0;
      continue;
    }
    const double w_motor = m.gear_ratio * dtheta_radps_[i];
    const double k = m.torque_constant_Nm_per_A;
    const double lo = std::max(-m.torque_limit_Nm, k * (-m.supply_V - k * w_motor) / m.resistance_ohm);
    const double hi = std::min(m.torque_limit_Nm, k * (m.supply_V - k * w_motor) / m.resistance_ohm);
    const double tau = std::clamp(drive[i].motor_torque_Nm, lo, hi);
    motor_torque_Nm_[i] = tau;
    const double J = p_.wheels[i].wheel_inertia_kgm2 + m.gear_ratio * m.gear_ratio * m.rotor_inertia_kgm2;
    inv_J[i] = 1.0 / J;
    const double tau_wheel = m.gear_ratio * m.efficiency * tau - m.viscous_Nms * dtheta_radps_[i] -
                             m.coulomb_Nm * std::tanh(dtheta_radps_[i] / 0.05);
    rate[i] = dtheta_radps_[i] + dt * tau_wheel * inv_J[i];
  }

  // Contact mass matrix K: du = K P (u = slip velocity, P = traction impulses).
  Eigen::Matrix4d K;
  std::array<double, kWheels> lever{};
  for (size_t i = 0; i < kWheels; ++i) lever[i] = cross(rho[i], d[i]);
  for (size_t i = 0; i < kWheels; ++i)
    for (size_t j = 0; j < kWheels; ++j)
      K(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          d[i].dot(d[j]) / mass_ + lever[i] * lever[j] / inertia_ + (i == j ? r_eff[i] * r_eff[i] * inv_J[i] : 0.0);
  Eigen::Vector4d u0;
  for (size_t i = 0; i < kWheels; ++i)
    u0(static_cast<Eigen::Index>(i)) = (v + omega * Eigen::Vector2d(-rho[i].y(), rho[i].x())).dot(d[i]) - r_eff[i] * rate[i];
  Eigen::Vector4d limit, P;
  const Eigen::Matrix2d R_world_body = rotation(T_world_body_.z());
  for (size_t i = 0; i < kWheels; ++i) {
    const Eigen::Vector2d p_world = T_world_body_.head<2>() + R_world_body * layout_[i].p_body_m;
    patch_under_[i] = -1;
    for (size_t k = 0; k < p_.friction.patches.size() && patch_under_[i] < 0; ++k)
      if ((p_world - p_.friction.patches[k].centre_world_m).norm() <= p_.friction.patches[k].radius_m)
        patch_under_[i] = static_cast<int>(k);
    double mu_s = p_.friction.mu_static, mu_k = p_.friction.mu_kinetic;
    if (patch_under_[i] >= 0) {
      mu_s = p_.friction.patches[static_cast<size_t>(patch_under_[i])].mu_static;
      mu_k = p_.friction.patches[static_cast<size_t>(patch_under_[i])].mu_kinetic;
    }
    const double mu = slipping_[i] ? mu_k : mu_s;
    limit(static_cast<Eigen::Index>(i)) = mu * load_N_[i] * dt;
    P(static_cast<Eigen::Index>(i)) = std::clamp(impulse_warm_[i], -limit(static_cast<Eigen::Index>(i)), limit(static_cast<Eigen::Index>(i)));
  }
  // Box-constrained solve: projected Gauss-Seidel finds which wheels hit their friction
  // limit, then the rolling wheels are solved exactly with the clamped ones held (repeated
  // while a rolling wheel would exceed its limit), so rolling wheels keep u = 0 to rounding.
  Eigen::Vector4d u = u0 + K * P;
  for (int it = 0; it < kSolverIterations; ++it) {
    for (Eigen::Index i = 0; i < kWheels; ++i) {
      const double Pi = std::clamp(P(i) - u(i) / K(i, i), -limit(i), limit(i));
      const double dP = Pi - P(i);
      if (dP != 0.0) {
        u += K.col(i) * dP;
        P(i) = Pi;
      }
    }
  }
  std::array<bool, kWheels> clamped{};
  for (Eigen::Index i = 0; i < kWheels; ++i) clamped[static_cast<size_t>(i)] = limit(i) <= 0 || std::abs(P(i)) >= limit(i);
  for (int pass = 0; pass < 2 * kWheels; ++pass) {
    std::vector<Eigen::Index> free;
    for (Eigen::Index i = 0; i < kWheels; ++i)
      if (!clamped[static_cast<size_t>(i)]) free.push_back(i);
    if (free.empty()) {
      if (!releaseOne(u0 + K * P, P, limit, clamped)) break;
      continue;
    }
    const Eigen::Index nf = static_cast<Eigen::Index>(free.size());
    Eigen::MatrixXd Kf(nf, nf);
    Eigen::VectorXd rhs(nf);
    for (Eigen::Index a = 0; a < nf; ++a) {
      rhs(a) = -u0(free[static_cast<size_t>(a)]);
      for (Eigen::Index j = 0; j < kWheels; ++j)
        if (clamped[static_cast<size_t>(j)]) rhs(a) -= K(free[static_cast<size_t>(a)], j) * P(j);
      for (Eigen::Index b = 0; b < nf; ++b) Kf(a, b) = K(free[static_cast<size_t>(a)], free[static_cast<size_t>(b)]);
    }
    const Eigen::VectorXd Pf = Kf.ldlt().solve(rhs);
    int worst = -1;
    double worst_excess = 0.0;
    for (Eigen::Index a = 0; a < nf; ++a) {
      const Eigen::Index i = free[static_cast<size_t>(a)];
      P(i) = Pf(a);
      const double excess = std::abs(Pf(a)) - limit(i);
      if (excess > worst_excess) {
        worst_excess = excess;
        worst = static_cast<int>(i);
      }
    }
    if (worst < 0) {
      if (!releaseOne(u0 + K * P, P, limit, clamped)) break;
      continue;
    }
    P(worst) = std::clamp(P(worst), -limit(worst), limit(worst));
    clamped[static_cast<size_t>(worst)] = true;
  }
  u = u0 + K * P;
  // Ground impulse P_i d_i acts on the chassis (through the axle) and -r_eff P_i on the wheel.
  for (size_t i = 0; i < kWheels; ++i) {
    const double Pi = P(static_cast<Eigen::Index>(i));
    v += Pi * d[i] / mass_;
    omega += Pi * lever[i] / inertia_;
    rate[i] -= Pi * r_eff[i] * inv_J[i];
    impulse_warm_[i] = Pi;
    traction_N_[i] = Pi / dt;
    slip_mps_[i] = u(static_cast<Eigen::Index>(i));
    slipping_[i] = clamped[i] && std::abs(u(static_cast<Eigen::Index>(i))) > p_.friction.slip_threshold_mps;
  }

  // Semi-implicit: the new velocities held over the step, pose by the exact arc.
  v_com_body_ = v;
  omega_radps_ = omega;
  const Eigen::Vector2d v_origin = v + omega * Eigen::Vector2d(c_body_.y(), -c_body_.x());
  const double a = omega * dt;
  const se2::Pose<double> T_world_next =
      se2::compose(se2::Pose<double>{T_world_body_.x(), T_world_body_.y(), T_world_body_.z()},
                   se2::exp(Eigen::Vector3d(dt * v_origin.x(), dt * v_origin.y(), a)));
  T_world_body_ << T_world_next.x, T_world_next.y, T_world_next.phi;
  for (size_t i = 0; i < kWheels; ++i) {
    dtheta_radps_[i] = rate[i];
    theta_rad_[i] += dt * rate[i];
  }
  const Eigen::Vector2d a_body = (v_com_body_ - v_rotated) / dt;
  a_body_filtered_ += (dt / (kAccelFilterTau_s + dt)) * (a_body - a_body_filtered_);
}

}  // namespace omniloc::sim
