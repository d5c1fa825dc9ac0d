#include <omniloc/fusion/calibration.h>

#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/travel_model.h>
#include <omniloc/core/se2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <stdexcept>

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>
#include <fmt/format.h>

#include "segment_cost.h"

namespace omniloc::fusion {
namespace {

struct Segment {
  size_t recording;
  double t_a, t_b;         // reference clock
  Eigen::Vector3d z;       // reference motion a -> b in frame a
};

struct RecordingData {
  Eigen::MatrixXd dtheta;
  const std::vector<double>* t_enc;
  double offset;           // parameter value (estimated or fixed)
  Eigen::Matrix3Xd features;  // motion-term features per encoder sample (empty: terms off)
  Eigen::Matrix3Xd xi;        // body increment per sample at the estimate the features come from
};

// Motion-term features (h_w, h_v, c2) of every sample from the odometry at the current
// estimate (reverse radii applied, motion terms not): the causal filter of travel_model.h.
void computeFeatures(const detail::WheelModel& model, const double* radii, const double* geometry,
                     const double* terms, bool reverse, const data::MotionTerms& shape, RecordingData& rec) {
  // The wheel-centre twist: lever arms without the reference offset.
  std::vector<double> centre(terms, terms + 2 + model.dx.size());
  centre[0] = centre[1] = 0.0;
  const Eigen::Matrix<double, 3, Eigen::Dynamic> J = detail::leastSquaresMap(model, radii, geometry, centre.data());
  const detail::TravelTerms plain{nullptr, reverse};
  const Eigen::Index K = rec.dtheta.cols();
  rec.features.setZero(3, K);
  rec.xi.setZero(3, K);
  odometry::MotionFeatureFilter filter(shape);
  const std::vector<double>& t = *rec.t_enc;
  for (Eigen::Index k = 1; k < K; ++k) {
    const double dt = t[static_cast<size_t>(k)] - t[static_cast<size_t>(k - 1)];
    rec.xi.col(k) = detail::sampleMotion(J, rec.dtheta, k, centre.data(), plain);
    if (!(dt > 0)) continue;
    const odometry::MotionFeatures f = filter.update(dt, rec.xi.col(k));
    rec.features.col(k) << f.h_w, f.h_v, f.c2;
  }
}

// How much of each kind of motion the recordings hold, from the smoothed wheel-centre twist
// (time constant tau_s): turning above 0.05 rad/s, straight below 0.02 rad/s; translating above
// 0.02 m/s, in place below 0.01 m/s. Translation [m] and rotation [rad] summed per kind.
struct Excitation {
  double translation_turning = 0, translation_straight = 0;
  double rotation_translating = 0, rotation_in_place = 0;
  double rotation_x = 0, rotation_y = 0;  // rotation while translating mostly along body x / y
};

Excitation motionExcitation(const std::vector<RecordingData>& rec, double tau_s) {
  Excitation e;
  for (const RecordingData& d : rec) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (Eigen::Index k = 1; k < d.xi.cols(); ++k) {
      const double dt = (*d.t_enc)[static_cast<size_t>(k)] - (*d.t_enc)[static_cast<size_t>(k - 1)];
      if (!(dt > 0)) continue;
      m += (1.0 - std::exp(-dt / tau_s)) * (d.xi.col(k) / dt - m);
      const double v = std::hypot(d.xi(0, k), d.xi(1, k)), w = std::abs(d.xi(2, k));
      const double sv = std::hypot(m.x(), m.y()), sw = std::abs(m.z());
      const bool turning = sw > 0.05, straight = sw < 0.02, moving = sv > 0.02, in_place = sv < 0.01;
      if (moving && turning) {
        e.translation_turning += v;
        e.rotation_translating += w;
        (std::abs(m.x()) > std::abs(m.y()) ? e.rotation_x : e.rotation_y) += w;
      }
      if (moving && straight) e.translation_straight += v;
      if (turning && in_place) e.rotation_in_place += w;
    }
  }
  return e;
}

double robustSigma(std::vector<double> v) {
  if (v.empty()) return 1.0;
  for (double& x : v) x = std::abs(x);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return 1.4826 * v[v.size() / 2];
}

}  // namespace

CalibrationResult calibrate(const data::Platform& platform,
                            const std::vector<CalibrationRecording>& recordings,
                            const CalibrationOptions& options) {
  if (recordings.empty()) throw std::invalid_argument("calibration needs at least one recording");
  const std::vector<data::WheelGeometry> wheels = platform.layout();
  const int n = static_cast<int>(wheels.size());
  detail::WheelModel model;
  std::vector<double> radii(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const data::WheelGeometry& w = wheels[static_cast<size_t>(i)];
    model.dx.push_back(std::cos(w.drive_angle_rad));
    model.dy.push_back(std::sin(w.drive_angle_rad));
    model.px.push_back(w.p_body_m.x());
    model.py.push_back(w.p_body_m.y());
    model.tan_roller.push_back(std::tan(w.roller_angle_rad));
    radii[static_cast<size_t>(i)] = w.radius_m;
  }
  double geometry[2] = {1.0, 1.0};  // wheel-position scale s, roller-angle scale rho
  double& scale = geometry[0];
  // Travel terms: [b_x, b_y, e_1..e_N, t, r, a] (segment_cost.h).
  const int n_terms = n + 5;
  std::vector<double> terms(static_cast<size_t>(n_terms), 0.0);
  const int i_motion = n + 2;

  CalibrationResult result;
  std::vector<RecordingData> rec(recordings.size());
  std::vector<Segment> segments;
  double total_rotation = 0;
  std::vector<double> wheel_travel(static_cast<size_t>(n), 0.0);
  for (size_t r = 0; r < recordings.size(); ++r) {
    const CalibrationRecording& in = recordings[r];
    if (in.encoders->wheel_count != n)
      throw std::invalid_argument(fmt::format("{}: {} encoder columns, platform has {} wheels", in.name,
                                              in.encoders->wheel_count, n));
    rec[r].dtheta = odometry::wheelIncrements(*in.encoders, platform);
    rec[r].t_enc = &in.encoders->t_encoder_s;
    rec[r].offset = in.initial_time_offset_s;
    for (int i = 0; i < n; ++i)
      wheel_travel[static_cast<size_t>(i)] += rec[r].dtheta.row(i).cwiseAbs().sum() * radii[static_cast<size_t>(i)];
    const double margin = in.estimate_time_offset ? options.max_time_offset_s : 0.0;
    const double t_lo = in.encoders->t_encoder_s.front() + margin, t_hi = in.encoders->t_encoder_s.back() - margin;
    const data::Trajectory& ref = in.reference;
    for (size_t k = 1; k < ref.size(); ++k)
      total_rotation += std::abs(se2::wrapToPi(ref.T_world_body[k].phi - ref.T_world_body[k - 1].phi));
    // Unwrapped reference heading, so that segments may turn by more than pi.
    std::vector<double> heading(ref.size(), 0.0);
    for (size_t k = 1; k < ref.size(); ++k)
      heading[k] = heading[k - 1] + se2::wrapToPi(ref.T_world_body[k].phi - ref.T_world_body[k - 1].phi);
    const double stride = options.stride_s > 0 && options.objective == Objective::kSegments ? options.stride_s : options.segment_s;
    int excluded = 0;
    double next_start = -std::numeric_limits<double>::infinity();
    size_t b = 0;
    for (size_t a = 0; a < ref.size(); ++a) {
      if (ref.t_s[a] + rec[r].offset <= t_lo || ref.t_s[a] < next_start - 1e-9) continue;
      b = std::max(b, a + 1);
      while (b < ref.size() && ref.t_s[b] - ref.t_s[a] < options.segment_s - 1e-9) ++b;
      if (b >= ref.size() || ref.t_s[b] + rec[r].offset >= t_hi) break;
      next_start = ref.t_s[a] + stride;
      const double ea = ref.t_s[a] + rec[r].offset, eb = ref.t_s[b] + rec[r].offset;
      const bool slip = std::any_of(in.excluded.begin(), in.excluded.end(), [&](const TimeInterval& iv) {
        return iv.t_start_s < eb && iv.t_end_s > ea;
      });
      if (slip) {
        ++excluded;
        continue;
      }
      const mrpt::math::TPose2D& pa = ref.T_world_body[a];
      const mrpt::math::TPose2D& pb = ref.T_world_body[b];
      const double c = std::cos(pa.phi), s = std::sin(pa.phi);
      const double dx = pb.x - pa.x, dy = pb.y - pa.y;
      segments.push_back({r, ref.t_s[a], ref.t_s[b],
                          Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy,
                                          heading[b] - heading[a])});
    }
    result.segments_excluded += excluded;
  }
  result.segments = static_cast<int>(segments.size());

  // Observability from the excitation of the recordings: held parameters stay at nominal.
  std::vector<int> held_radii;
  bool hold_scale = !options.estimate_half_base;
  bool hold_rho = !options.estimate_roller_angle ||
                        std::all_of(wheels.begin(), wheels.end(), [](const data::WheelGeometry& w) {
                          return std::abs(w.roller_angle_rad) < 1e-9;
                        });
  if (options.estimate_half_base && total_rotation < 0.5) {
    hold_scale = true;
    result.warnings.push_back(fmt::format(
        "half base not observable: the reference turns only {:.2f} rad in all (need > 0.5 rad); held at nominal",
        total_rotation));
  }
  for (int i = 0; i < n; ++i) {
    if (!options.estimate_radii) {
      held_radii.push_back(i);
    } else if (wheel_travel[static_cast<size_t>(i)] < 0.5) {
      held_radii.push_back(i);
      result.warnings.push_back(fmt::format(
          "radius of wheel {} not observable: it rolls only {:.3f} m (need > 0.5 m); held at nominal", i + 1,
          wheel_travel[static_cast<size_t>(i)]));
    }
  }
  // Travel terms: held (at zero) unless asked for and excited by the recordings.
  const bool motion_terms = options.estimate_motion_terms || options.estimate_motion_anisotropy;
  if (motion_terms)
    for (size_t r = 0; r < rec.size(); ++r)
      computeFeatures(model, radii.data(), geometry, terms.data(), false, options.motion_shape, rec[r]);
  std::vector<int> held_terms;
  auto holdTerm = [&](int i) {
    if (std::find(held_terms.begin(), held_terms.end(), i) == held_terms.end()) held_terms.push_back(i);
  };
  if (!options.estimate_reference_offset) {
    holdTerm(0);
    holdTerm(1);
  } else if (total_rotation < 1.0) {
    holdTerm(0);
    holdTerm(1);
    result.warnings.push_back(fmt::format(
        "reference offset not observable: the reference turns only {:.2f} rad in all (need > 1 rad); held at 0",
        total_rotation));
  }
  for (int i = 0; i < n; ++i) {
    if (!options.estimate_reverse_radii) {
      holdTerm(2 + i);
      continue;
    }
    double forward = 0, backward = 0;
    for (const RecordingData& d : rec)
      for (Eigen::Index k = 0; k < d.dtheta.cols(); ++k)
        (d.dtheta(i, k) > 0 ? forward : backward) += std::abs(d.dtheta(i, k)) * radii[static_cast<size_t>(i)];
    if (std::min(forward, backward) < 0.5) {
      holdTerm(2 + i);
      result.warnings.push_back(fmt::format(
          "reverse radius of wheel {} not observable: it rolls {:.2f} m forwards and {:.2f} m backwards (need > 0.5 m "
          "each); held equal to the forward radius",
          i + 1, forward, backward));
    }
  }
  if (!options.estimate_motion_terms) {
    holdTerm(i_motion);
    holdTerm(i_motion + 1);
  }
  if (!options.estimate_motion_anisotropy) {
    holdTerm(i_motion + 2);
  } else if (std::all_of(wheels.begin(), wheels.end(),
                         [](const data::WheelGeometry& w) { return std::abs(w.roller_angle_rad) < 1e-9; })) {
    // Body x and y differ physically only for mecanum rollers (drive along x, rollers at an angle).
    holdTerm(i_motion + 2);
    result.warnings.push_back("rotation anisotropy: no roller angle in the layout (omni wheels have no distinct body "
                              "axes); held at 0");
  }
  if (motion_terms) {
    const Excitation e = motionExcitation(rec, options.motion_shape.tau_s);
    const double tr_rot = e.translation_turning, tr_pure = e.translation_straight;
    const double rot_tr = e.rotation_translating, rot_pure = e.rotation_in_place, rot_x = e.rotation_x,
                 rot_y = e.rotation_y;
    // A term needs both kinds of motion in some bulk: at least 5 % of the translation (rotation)
    // with and without turning (translating), and 0.5 m (rad) of each.
    auto excited = [](double with, double without, double floor) {
      const double all = with + without;
      return std::min(with, without) >= std::max(floor, 0.05 * all);
    };
    if (options.estimate_motion_terms && !excited(tr_rot, tr_pure, 0.5)) {
      holdTerm(i_motion);
      result.warnings.push_back(fmt::format(
          "translation-while-rotating term not observable: {:.2f} m of translation while turning, {:.2f} m without "
          "(need > 0.5 m and 5 % each); held at 0",
          tr_rot, tr_pure));
    }
    if (options.estimate_motion_terms && !excited(rot_tr, rot_pure, 0.5)) {
      holdTerm(i_motion + 1);
      result.warnings.push_back(fmt::format(
          "rotation-while-translating term not observable: {:.2f} rad of rotation while translating, {:.2f} rad "
          "without (need > 0.5 rad and 5 % each); held at 0",
          rot_tr, rot_pure));
    }
    const bool anisotropy_held = std::find(held_terms.begin(), held_terms.end(), i_motion + 2) != held_terms.end();
    if (!anisotropy_held && (!excited(rot_x, rot_y, 0.5) || !excited(rot_tr, rot_pure, 0.5))) {
      holdTerm(i_motion + 2);
      result.warnings.push_back(fmt::format(
          "rotation anisotropy not observable: {:.2f} rad of rotation while translating along body x, {:.2f} rad "
          "along y, {:.2f} rad without translating (need > 0.5 rad and 5 % each); held at 0",
          rot_x, rot_y, rot_pure));
    }
  }
  const int free_params = (n - static_cast<int>(held_radii.size())) + (hold_scale ? 0 : 1) + (hold_rho ? 0 : 1) +
                          (n_terms - static_cast<int>(held_terms.size())) +
                          static_cast<int>(std::count_if(recordings.begin(), recordings.end(),
                                                         [](const auto& r) { return r.estimate_time_offset; }));
  if (result.segments < 3 * free_params)
    throw std::invalid_argument(fmt::format(
        "only {} usable segments of {} s for {} parameters: the reference and the encoders overlap too little",
        result.segments, options.segment_s, free_params));

  std::vector<double> offsets(recordings.size());
  for (size_t r = 0; r < recordings.size(); ++r) offsets[r] = rec[r].offset;
  double sigma_xy = options.sigma_xy_m,
         sigma_phi = options.heading_weight > 0 ? options.sigma_phi_rad / options.heading_weight
                                                : std::numeric_limits<double>::infinity();

  const bool reverse_terms = options.estimate_reverse_radii;
  auto travel = [&](size_t r) {
    return detail::TravelTerms{motion_terms ? &rec[r].features : nullptr, reverse_terms};
  };
  auto solve = [&](bool robust, int max_iterations, ceres::Solver::Summary& summary,
                   std::vector<double>* residuals, std::unique_ptr<ceres::Problem>* keep) {
    auto problem = std::make_unique<ceres::Problem>();
    std::vector<ceres::ResidualBlockId> data_blocks;
    auto add = [&](auto* functor, int residual_count, size_t r, bool robust_block) {
      using Functor = std::remove_pointer_t<decltype(functor)>;
      auto* cost = new ceres::DynamicAutoDiffCostFunction<Functor, 8>(functor);
      cost->AddParameterBlock(n);
      cost->AddParameterBlock(2);
      cost->AddParameterBlock(n_terms);
      std::vector<double*> blocks = {radii.data(), geometry, terms.data()};
      if (recordings[r].estimate_time_offset) {
        cost->AddParameterBlock(1);
        blocks.push_back(&offsets[r]);
      }
      cost->SetNumResiduals(residual_count);
      ceres::LossFunction* loss =
          robust_block && options.robust_scale > 0 ? new ceres::CauchyLoss(options.robust_scale) : nullptr;
      data_blocks.push_back(problem->AddResidualBlock(cost, loss, blocks));
    };
    if (options.objective == Objective::kSegments) {
      for (const Segment& s : segments)
        add(new detail::SegmentCost(&model, &rec[s.recording].dtheta, rec[s.recording].t_enc, travel(s.recording),
                                    s.t_a, s.t_b, s.z,
                                    sigma_xy, sigma_phi, recordings[s.recording].estimate_time_offset,
                                    offsets[s.recording]),
            3, s.recording, robust);
    } else {
      // Chain consecutive segments of each recording from its first one; a gap (an excluded
      // slip interval, a hole in the reference) starts a new chain at the next reference pose.
      for (size_t r = 0; r < recordings.size(); ++r) {
        std::vector<double> t_ref;
        std::vector<Eigen::Vector3d> z;
        Eigen::Vector3d pose = Eigen::Vector3d::Zero();
        auto flush = [&] {
          if (!z.empty()) {
            auto* f = new detail::TrajectoryCost(&model, &rec[r].dtheta, rec[r].t_enc, travel(r), t_ref, z, sigma_xy,
                                                 sigma_phi, recordings[r].estimate_time_offset, offsets[r]);
            add(f, f->numResiduals(), r, false);
          }
          t_ref.clear();
          z.clear();
          pose.setZero();
        };
        for (const Segment& s : segments) {
          if (s.recording != r) continue;
          if (!t_ref.empty() && std::abs(s.t_a - t_ref.back()) > 1e-9) flush();
          if (t_ref.empty()) t_ref.push_back(s.t_a);
          const double c = std::cos(pose.z()), sn = std::sin(pose.z());
          pose += Eigen::Vector3d(c * s.z.x() - sn * s.z.y(), sn * s.z.x() + c * s.z.y(), s.z.z());
          t_ref.push_back(s.t_b);
          z.push_back(pose);
        }
        flush();
      }
    }
    {
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
      Eigen::VectorXd b(n);
      for (int i = 0; i < n; ++i) {
        b(i) = wheels[static_cast<size_t>(i)].radius_m;
        A(i, i) = 1.0 / (options.prior_radius * b(i));
      }
      problem->AddResidualBlock(new ceres::NormalPrior(A, b), nullptr, radii.data());
      Eigen::Matrix2d Ag = Eigen::Vector2d(1.0 / options.prior_half_base, 1.0 / options.prior_roller_angle).asDiagonal();
      problem->AddResidualBlock(new ceres::NormalPrior(Ag, Eigen::Vector2d(1.0, 1.0)), nullptr, geometry);
      Eigen::VectorXd at(n_terms);
      at << 1.0 / options.prior_reference_offset_m, 1.0 / options.prior_reference_offset_m,
          Eigen::VectorXd::Constant(n, 1.0 / options.prior_reverse), Eigen::Vector3d::Constant(1.0 / options.prior_motion);
      problem->AddResidualBlock(new ceres::NormalPrior(at.asDiagonal(), Eigen::VectorXd::Zero(n_terms)), nullptr,
                                terms.data());
    }
    for (int i = 0; i < n; ++i) {
      problem->SetParameterLowerBound(radii.data(), i, 0.5 * wheels[static_cast<size_t>(i)].radius_m);
      problem->SetParameterUpperBound(radii.data(), i, 1.5 * wheels[static_cast<size_t>(i)].radius_m);
    }
    if (static_cast<int>(held_radii.size()) == n) {
      problem->SetParameterBlockConstant(radii.data());
    } else if (!held_radii.empty()) {
      problem->SetManifold(radii.data(), new ceres::SubsetManifold(n, held_radii));
    }
    {
      std::vector<int> held;
      if (hold_scale) held.push_back(0);
      if (hold_rho) held.push_back(1);
      if (held.size() == 2) problem->SetParameterBlockConstant(geometry);
      else if (held.size() == 1) problem->SetManifold(geometry, new ceres::SubsetManifold(2, held));
    }
    if (static_cast<int>(held_terms.size()) == n_terms) {
      problem->SetParameterBlockConstant(terms.data());
    } else if (!held_terms.empty()) {
      problem->SetManifold(terms.data(), new ceres::SubsetManifold(n_terms, held_terms));
    }
    for (size_t r = 0; r < recordings.size(); ++r) {
      if (!recordings[r].estimate_time_offset || !problem->HasParameterBlock(&offsets[r])) continue;
      problem->SetParameterLowerBound(&offsets[r], 0, recordings[r].initial_time_offset_s - options.max_time_offset_s);
      problem->SetParameterUpperBound(&offsets[r], 0, recordings[r].initial_time_offset_s + options.max_time_offset_s);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = max_iterations;
    so.num_threads = 2;
    so.minimizer_progress_to_stdout = options.verbose;
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    ceres::Solve(so, problem.get(), &summary);
    if (residuals) {
      ceres::Problem::EvaluateOptions eo;
      eo.apply_loss_function = false;
      eo.residual_blocks = data_blocks;
      problem->Evaluate(eo, nullptr, residuals, nullptr, nullptr);
    }
    if (keep) *keep = std::move(problem);
  };

  // Stage 1: plain least squares from nominal, then noise levels from the residuals' robust
  // spread; stage 2: Cauchy loss in units of those levels, so that slip that was not excluded
  // cannot pull the parameters.
  ceres::Solver::Summary s1, s2;
  std::vector<double> res;
  solve(false, options.max_iterations, s1, &res, nullptr);
  result.rms_before = std::sqrt(2 * s1.initial_cost / static_cast<double>(res.size()));
  std::vector<double> rxy, rphi;
  for (size_t k = 0; k + 2 < res.size(); k += 3) {
    rxy.push_back(res[k]);
    rxy.push_back(res[k + 1]);
    rphi.push_back(res[k + 2]);
  }
  sigma_xy *= std::max(robustSigma(rxy), 1e-6);
  sigma_phi *= std::max(robustSigma(rphi), 1e-6);
  if (options.heading_weight > 0) sigma_phi /= options.heading_weight;  // the spread weighted again
  auto refreshFeatures = [&] {
    if (motion_terms)
      for (size_t r = 0; r < rec.size(); ++r)
        computeFeatures(model, radii.data(), geometry, terms.data(), reverse_terms, options.motion_shape, rec[r]);
  };
  refreshFeatures();
  // The features depend on the estimate: stage 2 and a refresh until they settle.
  if (motion_terms)
    for (int k = 0; k < 3; ++k) {
      solve(true, options.max_iterations, s2, nullptr, nullptr);
      refreshFeatures();
    }
  // Stage 2, then covariance; a parameter whose posterior sigma exceeds half its prior sigma is
  // determined mostly by the prior, not the data: it is held at nominal (with a warning) and
  // stage 2 runs again.
  data::Calibration& c = result.calibration;
  auto writeTerms = [&](const std::vector<double>& term_sigma) {
    auto termHeld = [&](int i) { return std::find(held_terms.begin(), held_terms.end(), i) != held_terms.end(); };
    c.reference_offset_m.reset();
    c.reference_offset_sigma_m.reset();
    if (options.estimate_reference_offset) {
      c.reference_offset_m = Eigen::Vector2d(terms[0], terms[1]);
      c.reference_offset_sigma_m = Eigen::Vector2d(term_sigma[0], term_sigma[1]);
    }
    c.wheel_radii_reverse_m.clear();
    c.wheel_radii_reverse_sigma_m.clear();
    if (reverse_terms)
      for (int i = 0; i < n; ++i) {
        const size_t u = static_cast<size_t>(i);
        c.wheel_radii_reverse_m.push_back(radii[u] * (1 + terms[u + 2]));
        c.wheel_radii_reverse_sigma_m.push_back(termHeld(2 + i) ? 0.0 : radii[u] * term_sigma[u + 2]);
      }
    c.motion.reset();
    c.motion_sigma.reset();
    if (motion_terms) {
      data::MotionTerms m = options.motion_shape;
      m.translation_while_rotating = terms[static_cast<size_t>(i_motion)];
      m.rotation_while_translating = terms[static_cast<size_t>(i_motion + 1)];
      m.rotation_anisotropy = terms[static_cast<size_t>(i_motion + 2)];
      c.motion = m;
      c.motion_sigma = Eigen::Vector3d(term_sigma[static_cast<size_t>(i_motion)],
                                       term_sigma[static_cast<size_t>(i_motion + 1)],
                                       term_sigma[static_cast<size_t>(i_motion + 2)]);
    }
  };
  for (int pass = 0; pass < 2; ++pass) {
    std::unique_ptr<ceres::Problem> problem;
    solve(true, options.max_iterations, s2, &res, &problem);
    result.iterations = static_cast<int>(s1.iterations.size() + s2.iterations.size());
    result.converged = s2.termination_type == ceres::CONVERGENCE;
    double sum2 = 0;
    for (double v : res) sum2 += v * v;
    const double dof = static_cast<double>(res.size()) - free_params;
    result.rms_after = std::sqrt(sum2 / static_cast<double>(res.size()));
    result.sigma0 = std::sqrt(2 * s2.final_cost / dof);

    c.wheel_radii_m = radii;
    c.half_base_m = scale * platform.half_base_m;
    c.roller_angle_scale.reset();
    c.roller_angle_scale_sigma.reset();
    if (!hold_rho) {
      c.roller_angle_scale = geometry[1];
      c.roller_angle_scale_sigma = 0.0;
    }
    c.wheel_radii_sigma_m.assign(static_cast<size_t>(n), 0.0);
    c.half_base_sigma_m = 0.0;
    writeTerms(std::vector<double>(static_cast<size_t>(n_terms), 0.0));
    result.time_offsets_s = offsets;
    result.time_offset_sigmas_s.assign(recordings.size(), 0.0);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    co.min_reciprocal_condition_number = 1e-14;
    ceres::Covariance cov(co);
    std::vector<const double*> blocks;
    if (!problem->IsParameterBlockConstant(radii.data())) blocks.push_back(radii.data());
    if (!problem->IsParameterBlockConstant(geometry)) blocks.push_back(geometry);
    if (!problem->IsParameterBlockConstant(terms.data())) blocks.push_back(terms.data());
    for (size_t r = 0; r < recordings.size(); ++r)
      if (recordings[r].estimate_time_offset) blocks.push_back(&offsets[r]);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (const double* b : blocks) pairs.emplace_back(b, b);
    if (blocks.empty()) break;
    if (!cov.Compute(pairs, problem.get())) {
      result.warnings.push_back("covariance is rank deficient: the recordings do not determine all parameters together");
      break;
    }
    // Scaled by the a-posteriori variance of unit weight.
    const double f = result.sigma0 * result.sigma0;
    bool held_more = false;
    if (!problem->IsParameterBlockConstant(radii.data())) {
      std::vector<double> m(static_cast<size_t>(n * n));
      cov.GetCovarianceBlock(radii.data(), radii.data(), m.data());
      for (int i = 0; i < n; ++i) {
        const size_t u = static_cast<size_t>(i);
        if (std::find(held_radii.begin(), held_radii.end(), i) != held_radii.end()) continue;
        c.wheel_radii_sigma_m[u] = std::sqrt(f * m[static_cast<size_t>(i * n + i)]);
        if (c.wheel_radii_sigma_m[u] > 0.5 * options.prior_radius * wheels[u].radius_m) {
          result.warnings.push_back(fmt::format(
              "radius of wheel {} poorly determined (sigma {:.2g} m, mostly prior); held at nominal", i + 1,
              c.wheel_radii_sigma_m[u]));
          held_radii.push_back(i);
          held_more = true;
        }
      }
    }
    if (!problem->IsParameterBlockConstant(geometry)) {
      double v[4] = {0, 0, 0, 0};
      cov.GetCovarianceBlock(geometry, geometry, v);
      if (!hold_scale) {
        c.half_base_sigma_m = std::sqrt(f * v[0]) * platform.half_base_m;
        if (std::sqrt(f * v[0]) > 0.5 * options.prior_half_base) {
          result.warnings.push_back(fmt::format(
              "half base poorly determined (sigma {:.2g} m, mostly prior); held at nominal", *c.half_base_sigma_m));
          hold_scale = held_more = true;
        }
      }
      if (!hold_rho) {
        c.roller_angle_scale_sigma = std::sqrt(f * v[3]);
        if (*c.roller_angle_scale_sigma > 0.5 * options.prior_roller_angle) {
          result.warnings.push_back(fmt::format(
              "roller angle poorly determined (tan scale {:.3f} +- {:.3f}, mostly prior); held at nominal",
              geometry[1], *c.roller_angle_scale_sigma));
          hold_rho = held_more = true;
        }
      }
    }
    std::vector<double> term_sigma(static_cast<size_t>(n_terms), 0.0);
    if (!problem->IsParameterBlockConstant(terms.data())) {
      std::vector<double> m(static_cast<size_t>(n_terms * n_terms));
      cov.GetCovarianceBlock(terms.data(), terms.data(), m.data());
      for (int i = 0; i < n_terms; ++i) {
        if (std::find(held_terms.begin(), held_terms.end(), i) != held_terms.end()) continue;
        term_sigma[static_cast<size_t>(i)] = std::sqrt(f * m[static_cast<size_t>(i * n_terms + i)]);
        const double prior = i < 2 ? options.prior_reference_offset_m : i < 2 + n ? options.prior_reverse : options.prior_motion;
        if (term_sigma[static_cast<size_t>(i)] > 0.5 * prior) {
          static const char* kMotion[3] = {"translation-while-rotating term", "rotation-while-translating term",
                                           "rotation anisotropy"};
          const std::string name = i < 2 ? fmt::format("reference offset {}", i == 0 ? "x" : "y")
                                   : i < 2 + n ? fmt::format("reverse radius of wheel {}", i - 1)
                                               : std::string(kMotion[i - 2 - n]);
          result.warnings.push_back(fmt::format("{} poorly determined ({:.3g} +- {:.3g}, mostly prior); held at 0",
                                                name, terms[static_cast<size_t>(i)], term_sigma[static_cast<size_t>(i)]));
          holdTerm(i);
          held_more = true;
        }
      }
    }
    writeTerms(term_sigma);
    for (size_t r = 0; r < recordings.size(); ++r) {
      if (!recordings[r].estimate_time_offset) continue;
      double v = 0;
      cov.GetCovarianceBlock(&offsets[r], &offsets[r], &v);
      result.time_offset_sigmas_s[r] = std::sqrt(f * v);
    }
    if (!held_more) break;
    for (int i : held_terms) terms[static_cast<size_t>(i)] = 0.0;
    refreshFeatures();
    for (int i : held_radii) radii[static_cast<size_t>(i)] = wheels[static_cast<size_t>(i)].radius_m;
    if (hold_scale) geometry[0] = 1.0;
    if (hold_rho) geometry[1] = 1.0;
  }
  if (!result.converged)
    result.warnings.push_back(fmt::format("solver did not converge: {}", s2.message));
  if (recordings.front().estimate_time_offset) {
    c.camera_time_offset_s = offsets.front();
    c.camera_time_offset_sigma_s = result.time_offset_sigmas_s.front();
  }
  return result;
}

std::string formatSummary(const data::Platform& platform, const CalibrationResult& r) {
  const std::vector<data::WheelGeometry> wheels = platform.layout();
  std::string out = fmt::format("{:<22} {:>12} {:>12} {:>12} {:>9}\n", "parameter", "nominal", "calibrated",
                                "sigma", "change");
  for (size_t i = 0; i < wheels.size(); ++i)
    out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e} {:>8.3f}%\n", fmt::format("wheel {} radius [m]", i + 1),
                       wheels[i].radius_m, r.calibration.wheel_radii_m[i], r.calibration.wheel_radii_sigma_m[i],
                       100 * (r.calibration.wheel_radii_m[i] / wheels[i].radius_m - 1));
  out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e} {:>8.3f}%\n", "half base [m]", platform.half_base_m,
                     r.calibration.half_base_m, r.calibration.half_base_sigma_m.value_or(0),
                     100 * (r.calibration.half_base_m / platform.half_base_m - 1));
  if (r.calibration.roller_angle_scale)
    out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e} {:>8.3f}%\n", "roller tan scale", 1.0,
                       *r.calibration.roller_angle_scale, r.calibration.roller_angle_scale_sigma.value_or(0),
                       100 * (*r.calibration.roller_angle_scale - 1));
  const data::Calibration& c = r.calibration;
  for (size_t i = 0; i < c.wheel_radii_reverse_m.size(); ++i)
    out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e} {:>8.3f}%\n", fmt::format("wheel {} reverse [m]", i + 1),
                       c.wheel_radii_m[i], c.wheel_radii_reverse_m[i], c.wheel_radii_reverse_sigma_m[i],
                       100 * (c.wheel_radii_reverse_m[i] / c.wheel_radii_m[i] - 1));
  if (c.reference_offset_m)
    for (int k = 0; k < 2; ++k)
      out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e}\n", fmt::format("reference {} [m]", k == 0 ? "x" : "y"),
                         0.0, (*c.reference_offset_m)(k), (*c.reference_offset_sigma_m)(k));
  if (c.motion) {
    const double v[3] = {c.motion->translation_while_rotating, c.motion->rotation_while_translating,
                         c.motion->rotation_anisotropy};
    const char* names[3] = {"transl. while turning", "rotation while transl.", "rotation anisotropy"};
    for (int k = 0; k < 3; ++k)
      out += fmt::format("{:<22} {:>12.6f} {:>12.6f} {:>12.2e}\n", names[k], 0.0, v[k], (*c.motion_sigma)(k));
  }
  for (size_t k = 0; k < r.time_offsets_s.size(); ++k)
    if (r.time_offset_sigmas_s[k] > 0)
      out += fmt::format("{:<22} {:>12} {:>12.6f} {:>12.2e}\n", fmt::format("time offset {} [s]", k + 1), "",
                         r.time_offsets_s[k], r.time_offset_sigmas_s[k]);
  out += fmt::format("{} segments ({} excluded as slip), normalised rms {:.3f} -> {:.3f}, sigma0 {:.3f}, {} iterations{}\n",
                     r.segments, r.segments_excluded, r.rms_before, r.rms_after, r.sigma0, r.iterations,
                     r.converged ? "" : " (NOT converged)");
  for (const std::string& w : r.warnings) out += "warning: " + w + "\n";
  return out;
}

}  // namespace omniloc::fusion
