#include <omniloc/sim/closed_loop.h>

#include <omniloc/controller/position_control.h>
#include <omniloc/controller/statics.h>
#include <omniloc/controller/torque_control.h>
#include <omniloc/core/se2.h>
#include <omniloc/fusion/online_estimator.h>
#include <omniloc/odometry/twist_solver.h>
#include <omniloc/render/camera_render.h>
#include <omniloc/vision/pose_tracker.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>

#include <fmt/format.h>

#include "camera_effects.h"

namespace omniloc::sim {
namespace {

bool inside(const std::vector<Interval>& intervals, double t, int index = 0) {
  for (const Interval& i : intervals)
    if ((index == 0 || i.index == index) && t >= i.t_start_s && t <= i.t_end_s) return true;
  return false;
}

Eigen::Vector3d worldTwist(const Eigen::Vector3d& xi_body, double phi, double dt) {
  const double c = std::cos(phi), s = std::sin(phi);
  return Eigen::Vector3d(c * xi_body.x() - s * xi_body.y(), s * xi_body.x() + c * xi_body.y(), xi_body.z()) / dt;
}

struct CameraFrame {
  int64_t index;
  double t_capture_s;   // nominal exposure middle (frames.csv schedule), encoder clock
  bool delivered;       // in frames.csv
  bool pose;            // a pose measurement results (not occluded)
};

}  // namespace

Feedback parseFeedback(std::string_view name) {
  if (name == "odometry") return Feedback::kOdometry;
  if (name == "camera") return Feedback::kCamera;
  if (name == "fused") return Feedback::kFused;
  if (name == "truth") return Feedback::kTruth;
  throw std::invalid_argument(fmt::format("unknown feedback \"{}\" (odometry, camera, fused, truth)", name));
}

std::string_view feedbackName(Feedback feedback) {
  switch (feedback) {
    case Feedback::kOdometry: return "odometry";
    case Feedback::kCamera: return "camera";
    case Feedback::kFused: return "fused";
    case Feedback::kTruth: return "truth";
  }
  return "?";
}

ControlLaw parseControlLaw(std::string_view name) {
  if (name == "position") return ControlLaw::kPosition;
  if (name == "torque") return ControlLaw::kTorque;
  throw std::invalid_argument(fmt::format("unknown control law \"{}\" (position, torque)", name));
}

ClosedLoopResult runClosedLoop(const ScenarioConfig& scenario_in, const ClosedLoopConfig& cfg) {
  if (cfg.law == ControlLaw::kPosition && cfg.allocation != controller::Allocation::kLeastNorm)
    throw std::invalid_argument("an allocation applies to the torque law only (position control has none)");
  ScenarioConfig sc = scenario_in;
  sc.camera.random_occlusion = false;  // the occlusions are known before the run
  const double dt = sc.dt_s;
  const double duration = sc.duration_s > 0 ? sc.duration_s : sc.reference.duration_s() + 1.0;
  const data::Platform& nom = sc.nominal;
  const double g = nom.gear_ratio;
  const double rad_per_count = nom.radPerCount();  // wheel rad per motor count

  // Camera schedule (the formula of simulate()), drops and occlusions drawn here.
  std::vector<CameraFrame> frames;
  {
    std::mt19937_64 rng(sc.seed ^ 0xca3e7aULL);
    std::bernoulli_distribution drop(sc.camera.drop_probability);
    const double half = 0.5 * sc.camera.exposure_s;
    for (int64_t k = 0;; ++k) {
      const double t = half + 0.05 + static_cast<double>(k) / sc.camera.fps;
      if (t + half > duration) break;
      const bool delivered = !drop(rng) && !inside(cfg.camera.outages, t);
      frames.push_back({k, t, delivered, delivered && !inside(sc.camera.occlusions, t)});
    }
  }
  std::mt19937_64 noise_rng(sc.seed ^ 0x9015eULL);
  std::normal_distribution<double> normal;

  // Odometry: xi = J^+ dtheta (nominal).
  const Eigen::Matrix<double, 4, 3> J = data::wheelJacobian(nom.layout());
  const Eigen::Matrix<double, 3, 4> J_pinv = (J.transpose() * J).inverse() * J.transpose();
  const double q = rad_per_count;
  // The radius error is systematic: white per 1 ms increment it would average out. The k-th
  // increment since the last camera capture gets (2k + 1) (radius_sigma dtheta)^2, so that K
  // increments sum to (radius_sigma K dtheta)^2: sigma grows linearly with the distance since
  // the last camera fix (during dropouts too).
  double t_last_capture_s = 0.0;

  const Eigen::Vector3d x0 = sc.reference.sample(0.0).x_world;
  fusion::PoseBelief odo{0.0, x0, Eigen::Matrix3d::Zero()};
  fusion::OnlineEstimator fused;
  const Eigen::Matrix3d P0 = Eigen::Vector3d(1e-6, 1e-6, 1e-6).asDiagonal();
  fused.initialize(0.0, x0, P0);
  const Eigen::Matrix3d R = Eigen::Vector3d(cfg.camera.sigma_xy_m * cfg.camera.sigma_xy_m, cfg.camera.sigma_xy_m * cfg.camera.sigma_xy_m,
                                            cfg.camera.sigma_phi_rad * cfg.camera.sigma_phi_rad).asDiagonal();
  struct Pending {
    double t_arrive_s, t_capture_s;
    Eigen::Vector3d z;
    Eigen::Matrix3d R;
  };
  size_t delivered_count = 0;
  std::deque<Pending> pending;
  // render_and_track: recent truth for the exposure, the tracker, frames waiting for their exposure end.
  if (cfg.camera.render_and_track && !(cfg.camera.latency_s > 0.5 * sc.camera.exposure_s))
    throw std::invalid_argument("camera latency must exceed half the exposure to render and track");
  const data::CameraModel cam_model = simCamera(sc);
  std::unique_ptr<vision::PoseTracker> tracker;
  if (cfg.camera.render_and_track) tracker = vision::makePoseTracker(cam_model, nom);
  const render::CameraEffects fx = cameraEffects(sc.camera);
  const int exposure_steps = std::max(1, static_cast<int>(std::lround(sc.camera.exposure_s / dt)));
  data::Trajectory recent;  // truth of the last 50 ms
  std::deque<const CameraFrame*> exposing;
  controller::PoseEstimate camera_est{0.0, x0, Eigen::Vector3d::Zero(), R};
  std::optional<controller::PoseEstimate> camera_prev;
  size_t next_frame = 0;

  std::array<int64_t, kWheels> counts_prev{};
  double t_enc_prev = 0.0;
  bool have_counts = false;
  std::deque<Eigen::Vector3d> xi_window;  // body increments of the last kVelWindow steps
  constexpr size_t kVelWindow = 10;
  double t_est_s = 0.0;
  Eigen::Vector3d xd_body = Eigen::Vector3d::Zero();
  std::array<int64_t, kWheels> counts_rate_prev{};

  controller::FeedbackSupervisor supervisor(cfg.limits);
  controller::PositionController position(nom, servoGains(sc));

  // Torque law: the controller's model of the platform (nominal geometry, known masses).
  const double mass = sc.plant.totalMass();
  const double J_wheel = sc.plant.wheels[0].wheel_inertia_kgm2 + g * g * sc.plant.motors[0].rotor_inertia_kgm2;
  const double r = nom.wheel_radius_m, L = nom.half_base_m;
  controller::ForceGains fg;
  fg.inertia = Eigen::Vector3d(mass + 2 * J_wheel / (r * r), mass + 2 * J_wheel / (r * r),
                               sc.plant.yawInertiaAboutCom() + 4 * J_wheel * L * L / (r * r));
  fg.kp = Eigen::Vector3d(40.0 * fg.inertia.x(), 40.0 * fg.inertia.y(), 40.0 * fg.inertia.z());
  fg.kv = Eigen::Vector3d(12.0 * fg.inertia.x(), 12.0 * fg.inertia.y(), 12.0 * fg.inertia.z());
  controller::TorqueController torque(nom.layout(), {fg, cfg.allocation, sc.plant.friction.mu_static, 5.0, cfg.max_utilisation, cfg.force_limit});
  controller::Suspension suspension;
  suspension.weight_N = mass * sc.plant.gravity_mps2;
  for (int i = 0; i < kWheels; ++i) {
    suspension.stiffness_Npm(i) = sc.plant.wheels[static_cast<size_t>(i)].spring_N_per_m;
    suspension.floor_height_m(i) = sc.plant.wheels[static_cast<size_t>(i)].floor_height_m;
  }
  // Quasi-static loads at body acceleration a: the moment m h a of the inertial force acts as a
  // shift of the centre of mass by -h a / g (plant.h's load model, with the reference's a).
  auto setLoads = [&](const Eigen::Vector2d& a_body) {
    suspension.p_com_body_m = sc.plant.comBody() - sc.plant.comHeight() * a_body / sc.plant.gravity_mps2;
    torque.setNormalLoads(controller::wheelNormalLoads(nom.layout(), suspension).normal_N);
  };
  setLoads(Eigen::Vector2d::Zero());
  constexpr double kLoadTau_s = 0.02;
  Eigen::Vector2d a_load_body = Eigen::Vector2d::Zero();

  ClosedLoopResult out;
  const int64_t log_every = std::max<int64_t>(1, std::llround(1.0 / (sc.encoders.rate_hz * dt)));
  int64_t step = 0;
  Eigen::Vector4d tau_cmd = Eigen::Vector4d::Zero();
  Eigen::Vector3d last_estimate = x0;

  auto drive = [&](double t, const Plant& plant, const std::array<int64_t, kWheels>& counts, DriveArray& d) {
    // Encoders -> odometry increment.
    if (!have_counts) {
      counts_prev = counts;
      counts_rate_prev = counts;
      have_counts = true;
    } else if (!inside(cfg.encoder_outages, t)) {
      Eigen::Vector4d dtheta;
      for (int i = 0; i < kWheels; ++i)
        dtheta(i) = static_cast<double>(counts[static_cast<size_t>(i)] - counts_prev[static_cast<size_t>(i)]) * rad_per_count;
      const Eigen::Vector3d xi = J_pinv * dtheta;
      const double k_since_fix = std::floor((t - t_last_capture_s) / dt);
      const Eigen::Matrix3d Q = odometry::incrementCovariance(J_pinv, dtheta, q, cfg.radius_sigma, 2.0 * k_since_fix + 1.0);
      fusion::predict(odo, xi, Q, t);
      fused.addOdometry(t, xi, Q);
      xi_window.push_back(xi);
      if (xi_window.size() > kVelWindow) xi_window.pop_front();
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& x : xi_window) sum += x;
      xd_body = sum / static_cast<double>(xi_window.size());  // per step
      const double gap = t - t_enc_prev;
      if (gap > 1.5 * dt) xd_body = xi / (gap / dt);  // after an outage: the one long increment
      counts_prev = counts;
      t_enc_prev = t;
      t_est_s = t;
    }
    // Camera: capture, then deliver what has arrived.
    const Eigen::Vector3d T = plant.T_world_body();
    if (!cfg.camera.render_and_track) {
      while (next_frame < frames.size() && frames[next_frame].t_capture_s <= t) {
        const CameraFrame& f = frames[next_frame++];
        if (!f.pose) continue;
        const Eigen::Vector3d z(T.x() + cfg.camera.sigma_xy_m * normal(noise_rng), T.y() + cfg.camera.sigma_xy_m * normal(noise_rng),
                                T.z() + cfg.camera.sigma_phi_rad * normal(noise_rng));
        pending.push_back({t + cfg.camera.latency_s, t, z, R});
        ++out.camera_poses;
      }
    } else {
      recent.push_back(t, mrpt::math::TPose2D(T.x(), T.y(), T.z()));
      if (recent.size() > 60) {
        recent.t_s.erase(recent.t_s.begin());
        recent.T_world_body.erase(recent.T_world_body.begin());
      }
      while (next_frame < frames.size() && frames[next_frame].t_capture_s <= t) {
        const CameraFrame& f = frames[next_frame++];
        if (f.delivered) exposing.push_back(&f);  // occluded LEDs are rendered as such
      }
      // A frame whose exposure has ended: render it as writeVideo does, then track it.
      while (!exposing.empty() && exposing.front()->t_capture_s + 0.5 * sc.camera.exposure_s <= t) {
        const CameraFrame& f = *exposing.front();
        exposing.pop_front();
        render::FrameScene scene;
        for (int s = 0; s <= exposure_steps; ++s) {
          mrpt::math::TPose2D pose;
          const double ts = f.t_capture_s - 0.5 * sc.camera.exposure_s + sc.camera.exposure_s * s / exposure_steps;
          if (!data::interpolate(recent, std::min(ts, t), pose)) throw std::logic_error("runClosedLoop: exposure outside the truth buffer");
          scene.T_world_body_exposure.push_back(pose);
        }
        for (const Interval& o : sc.camera.occlusions)
          if (f.t_capture_s >= o.t_start_s && f.t_capture_s <= o.t_end_s) scene.led_visible[static_cast<size_t>(o.index - 1)] = false;
        scene.distractors_world = {distractorWorld(sc.camera, f.t_capture_s)};
        // The video's generator for frame k (the k-th delivered frame, as in writeVideo).
        const uint32_t k = static_cast<uint32_t>(delivered_count++);
        std::seed_seq seq{static_cast<uint32_t>(sc.seed), static_cast<uint32_t>(sc.seed >> 32), k};
        std::mt19937 frame_rng(seq);
        cv::Mat image = render::renderFrame(cam_model, nom, scene, fx, frame_rng);
        if (sc.camera.codec == VideoCodec::kMjpg) image = mjpgLuma(image, sc.camera.mjpg_quality);
        const vision::TrackResult tr = tracker->track(image, f.t_capture_s);
        if (!tr.has_pose()) {
          ++out.tracker_failures;
          continue;
        }
        pending.push_back({f.t_capture_s + cfg.camera.latency_s, f.t_capture_s,
                           Eigen::Vector3d(tr.T_world_body.x, tr.T_world_body.y, tr.T_world_body.phi), tr.covariance});
        ++out.camera_poses;
      }
    }
    while (!pending.empty() && pending.front().t_arrive_s <= t) {
      const Pending& p = pending.front();
      fused.addCamera(p.t_capture_s, p.z, p.R);
      t_last_capture_s = p.t_capture_s;
      camera_prev = camera_est;
      camera_est.t_s = p.t_capture_s;
      camera_est.x_world = p.z;
      camera_est.covariance = p.R;
      const double span = p.t_capture_s - camera_prev->t_s;
      camera_est.xd_world = span > 0 ? Eigen::Vector3d((p.z - camera_prev->x_world) / span) : Eigen::Vector3d::Zero();
      camera_est.xd_world.z() = span > 0 ? se2::wrapToPi(p.z.z() - camera_prev->x_world.z()) / span : 0.0;
      pending.pop_front();
    }
    // The estimate the controller sees.
    controller::PoseEstimate est;
    switch (cfg.feedback) {
      case Feedback::kTruth:
        est = {t, T, plant.twistWorld(), Eigen::Matrix3d::Zero()};
        break;
      case Feedback::kOdometry:  // the paper's setting: no uncertainty bound
        est = {t_est_s, odo.x_world, worldTwist(xd_body, odo.x_world.z(), dt), Eigen::Matrix3d::Zero()};
        break;
      case Feedback::kCamera:  // latency compensated: extrapolated to now with the camera velocity
        est = camera_est;
        est.x_world += (t - camera_est.t_s) * camera_est.xd_world;
        break;
      case Feedback::kFused: {
        const fusion::PoseBelief& b = fused.estimate();
        est = {b.t_s, b.x_world, worldTwist(xd_body, b.x_world.z(), dt), b.covariance};
        break;
      }
    }
    const controller::ReferenceSample ref = sc.reference.sample(t);
    if (supervisor.update(t, &est)) {
      if (cfg.law == ControlLaw::kPosition) {
        tau_cmd = position.update(ref.x_world, ref.xd_world, est.x_world, est.xd_world, dt);
      } else {
        setLoads(a_load_body);
        const Eigen::Vector4d tau_wheel = torque.step(ref, est.x_world, est.xd_world).tau_Nm;
        tau_cmd = tau_wheel / g;
        out.peak_planned_utilisation = std::max(out.peak_planned_utilisation, controller::peakUtilisation(tau_wheel, torque.capacity_Nm()));
        // The load transfer follows the acceleration this force gives (f_body = J_b^T tau, Eq. (5)),
        // through the suspension's response (kLoadTau_s, as the plant's).
        const Eigen::Vector3d f_body = torque.allocator().J_wheels_twist().transpose() * tau_wheel;
        // The floor transmits at most mu W horizontally: |a| <= mu g whatever the command asks.
        Eigen::Vector2d a_body = f_body.head<2>() / mass;
        const double a_max = sc.plant.friction.mu_static * sc.plant.gravity_mps2;
        if (a_body.norm() > a_max) a_body *= a_max / a_body.norm();
        a_load_body += (dt / (kLoadTau_s + dt)) * (a_body - a_load_body);
      }
    } else {
      if (out.stop == controller::StopReason::kNone) {
        out.stop = supervisor.reason();
        out.t_stop_s = supervisor.stopTime_s();
      }
      Eigen::Vector4d rate;
      for (int i = 0; i < kWheels; ++i)
        rate(i) = static_cast<double>(counts[static_cast<size_t>(i)] - counts_rate_prev[static_cast<size_t>(i)]) * rad_per_count * g / dt;
      tau_cmd = controller::brakeTorques(rate, cfg.brake_damping_Nms, sc.plant.motors[0].torque_limit_Nm);
    }
    counts_rate_prev = counts;
    for (int i = 0; i < kWheels; ++i) {
      d[static_cast<size_t>(i)].mode = WheelDrive::Mode::kTorque;
      d[static_cast<size_t>(i)].motor_torque_Nm = tau_cmd(i);
    }
    last_estimate = est.x_world;
    if (step % log_every == 0) out.control.push_back({t, ref.x_world, est.x_world, T, tau_cmd, supervisor.stopped()});
    ++step;
  };
  double sum_sq_tracking = 0.0;
  int64_t tracking_steps = 0;
  auto observe = [&](double t, const Plant& plant) {
    const double e = (sc.reference.sample(t).x_world.head<2>() - plant.T_world_body().head<2>()).norm();
    sum_sq_tracking += e * e;
    ++tracking_steps;
    out.max_tracking_error_m = std::max(out.max_tracking_error_m, e);
    bool any = false;
    for (int i = 0; i < kWheels; ++i) {
      const size_t w = static_cast<size_t>(i);
      any = any || plant.slipping()[w];
      const double cap = sc.plant.friction.mu_static * plant.normalLoad()[w];
      if (cap > 0) out.peak_utilisation = std::max(out.peak_utilisation, std::abs(plant.traction()[w]) / cap);
    }
    if (any) out.slip_time_s += dt;
  };
  out.sim = simulate(sc, observe, drive);
  if (tracking_steps > 0) out.rms_tracking_error_m = std::sqrt(sum_sq_tracking / static_cast<double>(tracking_steps));
  out.sim.frames = {};
  out.sim.dropped_frames.clear();
  for (const CameraFrame& f : frames) {
    if (f.delivered) {
      out.sim.frames.frame.push_back(f.index);
      out.sim.frames.t_camera_s.push_back(f.t_capture_s - sc.camera.time_offset_s);
    } else {
      out.sim.dropped_frames.push_back(f.index);
    }
  }
  const mrpt::math::TPose2D& last = out.sim.truth_1khz.T_world_body.back();
  const Eigen::Vector3d end = sc.reference.end();
  // The row of the last encoder sample (end of the run): the last estimate and command.
  out.control.push_back({out.sim.duration_s, sc.reference.sample(out.sim.duration_s).x_world, last_estimate,
                         Eigen::Vector3d(last.x, last.y, last.phi), tau_cmd, out.stop != controller::StopReason::kNone});
  out.final_error = Eigen::Vector3d(end.x() - last.x, end.y() - last.y, se2::wrapToPi(end.z() - last.phi));
  return out;
}

void writeControlCsv(const ClosedLoopResult& result, const std::filesystem::path& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(fmt::format("{}: cannot write", path.string()));
  f << "t_s,ref_x_m,ref_y_m,ref_phi_rad,est_x_m,est_y_m,est_phi_rad,true_x_m,true_y_m,true_phi_rad,"
       "tau1_Nm,tau2_Nm,tau3_Nm,tau4_Nm,stopped\n";
  for (const ControlSample& s : result.control)
    f << fmt::format("{:.4f},{:.7f},{:.7f},{:.7f},{:.7f},{:.7f},{:.7f},{:.7f},{:.7f},{:.7f},{:.5f},{:.5f},{:.5f},{:.5f},{}\n", s.t_s,
                     s.x_ref.x(), s.x_ref.y(), s.x_ref.z(), s.x_est.x(), s.x_est.y(), s.x_est.z(), s.x_true.x(), s.x_true.y(),
                     s.x_true.z(), s.motor_torque_Nm(0), s.motor_torque_Nm(1), s.motor_torque_Nm(2), s.motor_torque_Nm(3),
                     s.stopped ? 1 : 0);
  if (!f) throw std::runtime_error(fmt::format("{}: write failed", path.string()));
}

}  // namespace omniloc::sim
