#include <omniloc/sim/simulator.h>

#include <omniloc/controller/pid.h>
#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace omniloc::sim {
namespace {

// Counter of `bits` bits holding `value` (two's complement wrap into [0, 2^bits)).
int64_t wrapCounter(int64_t value, int bits) {
  if (bits <= 0) return value;
  const int64_t range = int64_t{1} << bits;
  return ((value % range) + range) % range;
}

// Slip interval bookkeeping: opens when a wheel starts slipping, closes when it rolls again;
// gaps shorter than kMergeGap_s are merged into one interval.
constexpr double kMergeGap_s = 0.02;

class SlipTracker {
 public:
  void update(double t, const std::array<bool, kWheels>& slipping, std::vector<Interval>& out) {
    for (int i = 0; i < kWheels; ++i) {
      const size_t w = static_cast<size_t>(i);
      if (slipping[w] && !open_[w]) {
        open_[w] = true;
        if (last_[w] >= 0 && t - out[static_cast<size_t>(last_[w])].t_end_s < kMergeGap_s) {
          current_[w] = last_[w];
        } else {
          out.push_back({t, t, i + 1});
          current_[w] = static_cast<int>(out.size()) - 1;
        }
      }
      if (open_[w]) out[static_cast<size_t>(current_[w])].t_end_s = t;
      if (!slipping[w] && open_[w]) {
        open_[w] = false;
        last_[w] = current_[w];
      }
    }
  }

 private:
  std::array<bool, kWheels> open_{};
  std::array<int, kWheels> current_{-1, -1, -1, -1}, last_{-1, -1, -1, -1};
};

// SlipTruthParams: per wheel, the slip and wheel turn over the trailing window of `steps`
// physics steps, tested at the window's centre time.
class DetectableSlipTracker {
 public:
  DetectableSlipTracker(const ScenarioConfig& c, double dt) : steps_(std::max<int64_t>(1, std::llround(c.slip_truth.window_s / dt))) {
    const Eigen::VectorXd n = odometry::nullVector(data::wheelJacobian(c.nominal.layout()));
    for (int i = 0; i < kWheels; ++i) n_[static_cast<size_t>(i)] = n(i);
    const double q = c.nominal.radPerCount();
    var_q_ = q * q / 6.0;
    sr2_ = c.slip_truth.radius_tolerance * c.slip_truth.radius_tolerance;
    const double z = odometry::slipThreshold(c.slip_truth.false_alarms_per_hour, static_cast<double>(steps_) * dt);
    z2_ = z * z;
    r_ = c.nominal.wheel_radius_m;
    gap_ = static_cast<double>(steps_) * dt;
    ring_.assign(static_cast<size_t>(steps_), {});
  }
  // After the step ending at t: slip velocities u [m/s], wheel rates [rad/s] and slip flags of that step.
  void update(double t, double dt, const WheelArray& u, const WheelArray& rate, const std::array<bool, kWheels>& slipping,
              std::vector<Interval>& out) {
    Sample& old = ring_[static_cast<size_t>(next_)];
    old.slipping = slipping;
    for (size_t i = 0; i < kWheels; ++i) {
      const double slip = u[i] * dt / r_, turn = rate[i] * dt;
      slip_[i] += slip - old.slip[i];
      turn_[i] += turn - old.turn[i];
      old.slip[i] = slip;
      old.turn[i] = turn;
    }
    next_ = (next_ + 1) % steps_;
    if (++seen_ < steps_) return;
    double var = var_q_;
    for (size_t j = 0; j < kWheels; ++j) var += sr2_ * n_[j] * n_[j] * turn_[j] * turn_[j];
    // The window's centre step (next_ is now the oldest).
    const int64_t centre = steps_ - 1 - steps_ / 2;
    const double tc = t - static_cast<double>(centre) * dt;
    const Sample& mid = ring_[static_cast<size_t>((next_ + steps_ / 2) % steps_)];
    for (int i = 0; i < kWheels; ++i) {
      const size_t w = static_cast<size_t>(i);
      const double s = n_[w] * slip_[w];
      if (mid.slipping[w] && s * s > z2_ * var) {
        if (open_[w] < 0) {
          if (last_[w] >= 0 && tc - out[static_cast<size_t>(last_[w])].t_end_s < gap_) {
            open_[w] = last_[w];
          } else {
            out.push_back({tc, tc, i + 1});
            open_[w] = static_cast<int>(out.size()) - 1;
          }
        }
        out[static_cast<size_t>(open_[w])].t_end_s = tc;
      } else if (open_[w] >= 0) {
        last_[w] = open_[w];
        open_[w] = -1;
      }
    }
  }

 private:
  struct Sample {
    WheelArray slip{}, turn{};
    std::array<bool, kWheels> slipping{};
  };
  int64_t steps_, next_ = 0, seen_ = 0;
  WheelArray n_{}, slip_{}, turn_{};
  double var_q_, sr2_, z2_, r_, gap_;
  std::vector<Sample> ring_;
  std::array<int, kWheels> open_{-1, -1, -1, -1}, last_{-1, -1, -1, -1};
};

}  // namespace

SimResult simulate(const ScenarioConfig& c, const StepObserver& observer) { return simulate(c, observer, {}); }

SimResult simulate(const ScenarioConfig& c, const StepObserver& observer, const DriveController& drive_controller) {
  SimResult res;
  std::mt19937_64 rng(c.seed);
  const double dt = c.dt_s;
  const double duration = c.duration_s > 0 ? c.duration_s : c.reference.duration_s() + 1.0;
  const int64_t steps = static_cast<int64_t>(std::llround(duration / dt));
  if (c.physics_substeps < 1) throw std::invalid_argument("simulate: physics_substeps must be >= 1");
  res.duration_s = static_cast<double>(steps) * dt;

  const data::Platform& nom = c.nominal;
  const double counts_per_motor_rad = nom.encoder_counts_per_rev / (2.0 * std::numbers::pi);
  const double g = nom.gear_ratio;
  std::uniform_int_distribution<int64_t> start_dist(0, nom.encoder_bits > 0 ? (int64_t{1} << nom.encoder_bits) - 1 : 0);
  for (int i = 0; i < kWheels; ++i) res.start_counts[static_cast<size_t>(i)] = c.encoders.random_start ? start_dist(rng) : 0;

  Plant plant(c.plant, c.reference.sample(0.0).x_world);

  // Servo state (motor side, rad). Eq. (4): tau = kp e + kv de/dt + ki int(e).
  WheelArray target{}, err_prev{};
  std::vector<controller::Pid> pids(kWheels, controller::Pid(servoGains(c)));
  const int64_t log_every = std::max<int64_t>(1, std::llround(1.0 / (c.encoders.rate_hz * dt)));
  if (!(2.0 * c.encoders.jitter_s < static_cast<double>(log_every) * dt))
    throw std::invalid_argument("simulate: encoder jitter must stay below half the logging period");
  std::uniform_real_distribution<double> jitter(-c.encoders.jitter_s, c.encoders.jitter_s);
  res.encoders.wheel_count = kWheels;
  SlipTracker slips;
  DetectableSlipTracker detectable(c, dt);
  WheelArray load_sum{};

  auto counts = [&](int i) {
    return static_cast<int64_t>(std::floor(g * plant.wheelAngle()[static_cast<size_t>(i)] * counts_per_motor_rad));
  };
  auto log = [&](double t) {
    const Eigen::Vector3d T = plant.T_world_body();
    res.groundtruth.push_back(t, mrpt::math::TPose2D(T.x(), T.y(), T.z()));
    // Jitter < period / 2 keeps the stamps increasing; the first sample is the log's time origin.
    res.encoders.t_encoder_s.push_back(res.encoders.t_encoder_s.empty() ? t : t + jitter(rng));
    for (int i = 0; i < kWheels; ++i)
      res.encoders.ticks.push_back(wrapCounter(counts(i) + res.start_counts[static_cast<size_t>(i)], nom.encoder_bits));
  };
  auto truth = [&](double t) {
    const Eigen::Vector3d T = plant.T_world_body();
    res.truth_1khz.push_back(t, mrpt::math::TPose2D(T.x(), T.y(), T.z()));
  };
  log(0.0);
  truth(0.0);

  const Eigen::Matrix<double, kWheels, 3> J_true = data::wheelJacobian(c.plant.trueLayout());
  Eigen::Vector2d arm_from = c.plant.chassis.arm_com_body_m;
  size_t move = 0;
  for (int64_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (move < c.arm_moves.size() && t >= c.arm_moves[move].t_start_s) {
      const ArmMove& m = c.arm_moves[move];
      const double f = std::min(1.0, (t - m.t_start_s) / std::max(m.t_end_s - m.t_start_s, dt));
      plant.setArmCom(arm_from + f * (m.arm_com_body_m - arm_from));
      if (f >= 1.0) {
        arm_from = m.arm_com_body_m;
        ++move;
      }
    }
    const controller::ReferenceSample ref = c.reference.sample(t);
    // Eq. (1): wheel rates of the reference motion through the nominal Jacobian.
    Eigen::Vector4d wheel_rate;
    if (c.servo.true_geometry_targets) {
      const double cs = std::cos(ref.x_world.z()), sn = std::sin(ref.x_world.z());
      const Eigen::Vector3d rate_body(cs * ref.xd_world.x() + sn * ref.xd_world.y(),
                                      -sn * ref.xd_world.x() + cs * ref.xd_world.y(), ref.xd_world.z());
      wheel_rate = J_true * rate_body;
    } else {
      wheel_rate = data::paperJacobianWorld(nom.wheel_radius_m, nom.half_base_m, ref.x_world.z()) * ref.xd_world;
    }
    DriveArray drive;
    if (drive_controller) {
      std::array<int64_t, kWheels> motor_counts{};
      for (int i = 0; i < kWheels; ++i) motor_counts[static_cast<size_t>(i)] = counts(i);
      drive_controller(t, plant, motor_counts, drive);
    }
    for (int i = 0; i < kWheels; ++i) {
      const size_t w = static_cast<size_t>(i);
      if (!c.servo.powered[w]) {
        drive[w] = WheelDrive{};
        continue;
      }
      if (drive_controller) continue;
      if (c.servo.ideal) {
        drive[w].mode = WheelDrive::Mode::kIdealRate;
        drive[w].rate_radps = wheel_rate(i);
        continue;
      }
      const double measured = static_cast<double>(counts(i)) / counts_per_motor_rad;
      const double e = target[w] - measured;
      const double de = k == 0 ? 0.0 : (e - err_prev[w]) / dt;
      err_prev[w] = e;
      drive[w].motor_torque_Nm = pids[w].update(e, de, dt);
    }
    // The drive is held over the servo period; the plant may integrate it in sub-steps.
    const double dt_plant = dt / static_cast<double>(c.physics_substeps);
    for (int s = 0; s < c.physics_substeps; ++s) {
      plant.step(dt_plant, drive);
      for (size_t w = 0; w < kWheels; ++w) res.slip_distance_m[w] += std::abs(plant.slipVelocity()[w]) * dt_plant;
    }
    for (int i = 0; i < kWheels; ++i) {
      const size_t w = static_cast<size_t>(i);
      target[w] += dt * g * wheel_rate(i);
      load_sum[w] += plant.normalLoad()[w];
    }
    const double t_next = static_cast<double>(k + 1) * dt;
    slips.update(t_next, plant.slipping(), res.slips);
    detectable.update(t_next, dt, plant.slipVelocity(), plant.wheelRate(), plant.slipping(), res.detectable_slips);
    truth(t_next);
    if (observer) observer(t_next, plant);
    if ((k + 1) % log_every == 0) log(t_next);
  }
  for (int i = 0; i < kWheels; ++i) res.mean_normal_load_N[static_cast<size_t>(i)] = load_sum[static_cast<size_t>(i)] / static_cast<double>(std::max<int64_t>(steps, 1));

  // Camera: frames every 1/fps on the encoder clock (stamp = exposure middle), some dropped.
  std::bernoulli_distribution drop(c.camera.drop_probability);
  const double half_exposure = 0.5 * c.camera.exposure_s;
  int64_t index = 0;
  for (double t = half_exposure + 0.05; t + half_exposure <= res.duration_s; t = half_exposure + 0.05 + static_cast<double>(index) / c.camera.fps) {
    if (drop(rng)) {
      res.dropped_frames.push_back(index);
    } else {
      res.frames.frame.push_back(index);
      res.frames.t_camera_s.push_back(t - c.camera.time_offset_s);
    }
    ++index;
  }
  res.occlusions = c.camera.occlusions;
  if (c.camera.random_occlusion && res.duration_s > 2.0) {
    std::uniform_real_distribution<double> start(0.25 * res.duration_s, 0.75 * res.duration_s - 0.6);
    std::uniform_int_distribution<int> led(1, 3);
    const double t0 = start(rng);
    res.occlusions.push_back({t0, t0 + 0.6, led(rng)});
  }
  return res;
}

}  // namespace omniloc::sim
