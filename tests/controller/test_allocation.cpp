#include <omniloc/controller/allocation.h>
#include <omniloc/controller/statics.h>
#include <omniloc/controller/torque_control.h>
#include <omniloc/data/optiodom.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>
#include <Eigen/SVD>

namespace omniloc::controller {
namespace {

constexpr double kR = 0.1, kL = 0.25;

std::vector<std::vector<data::WheelGeometry>> layouts() {
  const double q = std::numbers::pi / 4;
  return {data::paperLayout(kR, kL),
          data::optiOdomPlatform({"omni4", {0.2, 0.2}, {0.06, 0.061, 0.059, 0.0605}}).layout(),
          {{Eigen::Vector2d(0.2, 0.15), 0.0, -q, 0.05},
           {Eigen::Vector2d(0.2, -0.15), 0.0, q, 0.05},
           {Eigen::Vector2d(-0.2, 0.15), 0.0, q, 0.05},
           {Eigen::Vector2d(-0.2, -0.15), 0.0, -q, 0.048}}};
}

Eigen::Matrix<double, 4, 3> jacobianWorld(const TorqueAllocator& alloc, double phi) {
  Eigen::Matrix3d R_body_world;
  R_body_world << std::cos(phi), std::sin(phi), 0, -std::sin(phi), std::cos(phi), 0, 0, 0, 1;
  return alloc.J_wheels_twist() * R_body_world;
}

// Golden-section refinement of a 1-D function's minimum around a grid minimum: brute force.
template <class F>
double bruteForceArgmin(F f, double lo, double hi, int grid = 20001) {
  double best = lo, fbest = f(lo);
  const double step = (hi - lo) / (grid - 1);
  for (int k = 1; k < grid; ++k) {
    const double x = lo + k * step;
    if (f(x) < fbest) fbest = f(best = x);
  }
  double a = std::max(lo, best - step), b = std::min(hi, best + step);
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 200; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (f(c) < f(d))
      b = d;
    else
      a = c;
  }
  return 0.5 * (a + b);
}

TEST(Allocation, NullVectorSpansKernelOfJT) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (const auto& wheels : layouts()) {
    const TorqueAllocator alloc(wheels);
    const Eigen::Vector4d& n = alloc.nullVector();
    EXPECT_NEAR(n.norm(), 1.0, 1e-15);
    for (int trial = 0; trial < 10; ++trial)
      EXPECT_LT((jacobianWorld(alloc, u(rng)).transpose() * n).norm(), 1e-12);
    // The SVD's fourth left singular vector spans the same line.
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(alloc.J_wheels_twist(), Eigen::ComputeFullU);
    EXPECT_NEAR(std::abs(svd.matrixU().col(3).dot(n)), 1.0, 1e-12);
  }
  const TorqueAllocator paper(data::paperLayout(kR, kL));
  EXPECT_LT((paper.nullVector() - Eigen::Vector4d(1, -1, 1, -1) / 2).norm(), 1e-15);
  EXPECT_THROW(TorqueAllocator(std::vector<data::WheelGeometry>(3, data::paperLayout(kR, kL)[0])),
               std::invalid_argument);
}

// Eq. (5)-(7): every allocation reproduces f_d exactly; tau0 is the SVD minimum-norm solution.
TEST(Allocation, TorquesReproduceDesiredForce) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0), load(50.0, 150.0);
  for (const auto& wheels : layouts()) {
    const TorqueAllocator alloc(wheels);
    for (int trial = 0; trial < 50; ++trial) {
      const double phi = 3 * u(rng);
      const Eigen::Vector3d f(20 * u(rng), 20 * u(rng), 5 * u(rng));
      const Eigen::Vector4d N(load(rng), load(rng), load(rng), load(rng));
      const Eigen::Matrix<double, 3, 4> Jt = jacobianWorld(alloc, phi).transpose();
      const Eigen::Vector4d tau_svd =
          Eigen::MatrixXd(Jt).jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(f);
      EXPECT_LT((alloc.leastNorm(f, phi) - tau_svd).norm(), 1e-12 * tau_svd.norm());
      for (Allocation a : {Allocation::kLeastNorm, Allocation::kPaper, Allocation::kMinMax}) {
        const AllocationResult r = alloc.allocate(a, f, phi, N, 0.6, 10.0);
        EXPECT_LT((Jt * r.tau_Nm - f).norm(), 1e-12 * f.norm()) << allocationName(a);
      }
    }
  }
}

// Eq. (12)-(13): the closed-form alpha maximises H^2 over the bound, as a brute-force search
// finds, and H itself whenever a = w . tau0 > 0.
TEST(Allocation, PaperAlphaMatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0), load(20.0, 200.0);
  const TorqueAllocator alloc(data::paperLayout(kR, kL));
  const double limit = 5.0;
  int interior = 0, bounded = 0, positive_a = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d f(20 * u(rng), 20 * u(rng), 5 * u(rng));
    const Eigen::Vector4d N(load(rng), load(rng), load(rng), load(rng));
    const Eigen::Vector4d tau0 = alloc.leastNorm(f, u(rng));
    const Eigen::Vector4d& n = alloc.nullVector();
    bool at_limit = false;
    const double alpha = alloc.paperAlpha(tau0, N, limit, &at_limit);
    auto H = [&](double a) { return paperCriterion(tau0 + a * n, N); };
    const double brute = bruteForceArgmin([&](double a) { return -H(a) * H(a); }, -limit, limit);
    EXPECT_NEAR(alpha, brute, 1e-6) << "trial " << trial;
    EXPECT_GE(H(alpha) * H(alpha), H(brute) * H(brute) - 1e-14);
    (at_limit ? bounded : interior)++;
    if (N.dot(tau0) > 0 && !at_limit) {
      ++positive_a;
      const double brute_H = bruteForceArgmin([&](double a) { return -H(a); }, -limit, limit);
      EXPECT_NEAR(alpha, brute_H, 1e-6) << "trial " << trial;
    }
  }
  EXPECT_GT(interior, 50);
  EXPECT_GT(bounded, 5);
  EXPECT_GT(positive_a, 25);
}

// min-max friction utilisation: the exact breakpoint solution equals a brute-force search and
// is never worse than least-norm; strictly better when the loads differ.
TEST(Allocation, MinMaxNeverWorseThanLeastNorm) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0), load(20.0, 200.0);
  for (const auto& wheels : layouts()) {
    const TorqueAllocator alloc(wheels);
    int strictly_better = 0;
    for (int trial = 0; trial < 300; ++trial) {
      const Eigen::Vector3d f(20 * u(rng), 20 * u(rng), 5 * u(rng));
      const Eigen::Vector4d N(load(rng), load(rng), load(rng), load(rng));
      const double phi = 3 * u(rng), mu = 0.5;
      const Eigen::Vector4d C = alloc.frictionCapacity(N, mu);
      const Eigen::Vector4d tau0 = alloc.leastNorm(f, phi);
      const AllocationResult mm = alloc.allocate(Allocation::kMinMax, f, phi, N, mu, 1.0);
      const double u_ln = peakUtilisation(tau0, C), u_mm = peakUtilisation(mm.tau_Nm, C);
      EXPECT_LE(u_mm, u_ln * (1 + 1e-12));
      const AllocationResult pa = alloc.allocate(Allocation::kPaper, f, phi, N, mu, 10.0);
      EXPECT_LE(u_mm, peakUtilisation(pa.tau_Nm, C) * (1 + 1e-12));
      if (u_mm < u_ln * (1 - 1e-3)) ++strictly_better;
      auto F = [&](double a) { return peakUtilisation(tau0 + a * alloc.nullVector(), C); };
      const double brute = bruteForceArgmin(F, -20.0, 20.0);
      EXPECT_NEAR(u_mm, F(brute), 1e-9 * u_ln) << "trial " << trial;
    }
    EXPECT_GT(strictly_better, 250);
  }
}

TEST(Statics, LoadsSatisfyEquilibriumAndCompatibility) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const auto& wheels : layouts()) {
    for (int trial = 0; trial < 20; ++trial) {
      Suspension s;
      s.weight_N = 450.0;
      s.p_com_body_m = 0.03 * Eigen::Vector2d(u(rng), u(rng));
      s.stiffness_Npm = 2e4 * (Eigen::Vector4d::Ones() + 0.3 * Eigen::Vector4d::Random());
      s.floor_height_m = 0.002 * Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng));
      const WheelLoads loads = wheelNormalLoads(wheels, s);
      ASSERT_EQ(loads.lifted_wheel, -1);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix<double, 4, 3> G;
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector2d& p = wheels[static_cast<size_t>(i)].p_body_m;
        sum += loads.normal_N(i) * Eigen::Vector3d(1, p.x(), p.y());
        G.row(i) << 1, p.x(), p.y();
      }
      EXPECT_LT(
          (sum - s.weight_N * Eigen::Vector3d(1, s.p_com_body_m.x(), s.p_com_body_m.y())).norm(),
          1e-9);
      // Chassis heights above the springs lie on one plane.
      const Eigen::Vector4d z = s.floor_height_m - loads.normal_N.cwiseQuotient(s.stiffness_Npm);
      const Eigen::Vector3d plane = G.colPivHouseholderQr().solve(z);
      EXPECT_LT((G * plane - z).norm(), 1e-15);
    }
  }
}

// Flat floor, rigid chassis, paper layout: diagonal sums are equal for any centre of mass, so
// b = w . n = 0 and the paper's criterion returns least-norm; min-max still helps.
TEST(Statics, PaperCriterionCollapsesToLeastNormOnFlatFloor) {
  const auto wheels = data::paperLayout(kR, kL);
  const TorqueAllocator alloc(wheels);
  Suspension s;
  s.weight_N = 450.0;
  s.p_com_body_m = Eigen::Vector2d(0.08, -0.05);  // the arm reaching forward-right
  const WheelLoads loads = wheelNormalLoads(wheels, s);
  const Eigen::Vector4d& N = loads.normal_N;
  EXPECT_GT(N.maxCoeff() - N.minCoeff(), 100.0);  // loads are far from equal ...
  EXPECT_NEAR(N(0) + N(2), N(1) + N(3), 1e-9);    // ... but the diagonal sums are not
  // Equal loads (centre of mass centred) and motion along x = y: a = b = 0, H = 0 for all alpha.
  s.p_com_body_m.setZero();
  const Eigen::Vector4d N_equal = wheelNormalLoads(wheels, s).normal_N;
  EXPECT_EQ(alloc.allocate(Allocation::kPaper, Eigen::Vector3d(20, 20, 0), 0.0, N_equal, 0.5, 10.0)
                .alpha_Nm,
            0.0);
  const Eigen::Vector3d f(10.0, 25.0, 2.0);
  for (double phi : {0.0, 0.7, -2.0}) {
    const AllocationResult paper = alloc.allocate(Allocation::kPaper, f, phi, N, 0.5, 10.0);
    EXPECT_LT(std::abs(paper.alpha_Nm), 1e-12);
    const Eigen::Vector4d C = alloc.frictionCapacity(N, 0.5);
    const AllocationResult mm = alloc.allocate(Allocation::kMinMax, f, phi, N, 0.5, 10.0);
    EXPECT_LT(peakUtilisation(mm.tau_Nm, C), 0.9 * peakUtilisation(paper.tau_Nm, C));
  }
}

// Uneven floor (wheel 1 on a 3 mm bump): the diagonal sums differ by k h and the paper's
// alpha acts. Driving along y with the centre of mass forward, it moves torque from the light
// wheel 3 to the loaded wheel 1 and lowers the peak friction utilisation; it is no friction
// criterion though (along x = y on the same floor it raises it), and min-max bounds both.
TEST(Statics, PaperCriterionActsOnUnevenFloor) {
  const auto wheels = data::paperLayout(kR, kL);
  const TorqueAllocator alloc(wheels);
  Suspension s;
  s.weight_N = 450.0;
  s.p_com_body_m = Eigen::Vector2d(0.05, 0.0);
  s.floor_height_m = Eigen::Vector4d(0.003, 0, 0, 0);
  const Eigen::Vector4d N = wheelNormalLoads(wheels, s).normal_N;
  EXPECT_NEAR((N(0) + N(2)) - (N(1) + N(3)), 2e4 * 0.003, 1e-9);
  const Eigen::Vector4d C = alloc.frictionCapacity(N, 0.5);
  const Eigen::Vector4d& n = alloc.nullVector();

  const Eigen::Vector4d tau0 = alloc.leastNorm(Eigen::Vector3d(0.0, 20.0, 0.0), 0.0);
  bool at_limit = true;
  const double alpha = alloc.paperAlpha(tau0, N, 10.0, &at_limit);
  EXPECT_FALSE(at_limit);
  EXPECT_GT(std::abs(alpha), 0.1);
  EXPECT_GT(paperCriterion(tau0 + alpha * n, N), paperCriterion(tau0, N) + 1e-2);
  const double u_ln = peakUtilisation(tau0, C), u_paper = peakUtilisation(tau0 + alpha * n, C);
  EXPECT_LT(u_paper, 0.8 * u_ln);
  EXPECT_LE(peakUtilisation(tau0 + alloc.minMaxAlpha(tau0, C) * n, C), u_paper);

  const Eigen::Vector4d tau_diag = alloc.leastNorm(Eigen::Vector3d(20.0, 20.0, 0.0), 0.0);
  const double alpha_diag = alloc.paperAlpha(tau_diag, N, 10.0);
  EXPECT_GT(peakUtilisation(tau_diag + alpha_diag * n, C), 1.2 * peakUtilisation(tau_diag, C));
  EXPECT_LE(peakUtilisation(tau_diag + alloc.minMaxAlpha(tau_diag, C) * n, C),
            peakUtilisation(tau_diag, C));
}

// With the centre of mass centred, a bump under wheel 1 and motion along x = y, w . tau0 = 0:
// H^2 grows monotonically in |alpha| and only the bound stops it.
TEST(Statics, PaperCriterionDegeneratesWhenWDotTau0IsZero) {
  const auto wheels = data::paperLayout(kR, kL);
  const TorqueAllocator alloc(wheels);
  Suspension s;
  s.weight_N = 450.0;
  s.floor_height_m = Eigen::Vector4d(0.003, 0, 0, 0);
  const Eigen::Vector4d N = wheelNormalLoads(wheels, s).normal_N;
  const Eigen::Vector4d tau0 = alloc.leastNorm(Eigen::Vector3d(20.0, 20.0, 0.0), 0.0);
  EXPECT_NEAR(N.dot(tau0), 0.0, 1e-9);
  bool at_limit = false;
  const double alpha = alloc.paperAlpha(tau0, N, 3.0, &at_limit);
  EXPECT_TRUE(at_limit);
  EXPECT_EQ(std::abs(alpha), 3.0);
  EXPECT_GT(paperCriterion(tau0 + alpha * alloc.nullVector(), N), 0.0);
}

TEST(Statics, LiftedWheelAndTipping) {
  const auto wheels = data::paperLayout(kR, kL);
  Suspension s;
  s.weight_N = 450.0;
  s.p_com_body_m = Eigen::Vector2d(-0.05, 0.0);
  s.floor_height_m = Eigen::Vector4d(-0.02, 0, 0, 0);  // a 2 cm dip under wheel 1
  const WheelLoads loads = wheelNormalLoads(wheels, s);
  EXPECT_EQ(loads.lifted_wheel, 0);
  EXPECT_EQ(loads.normal_N(0), 0.0);
  // Wheels 2 and 4 share the weight's moment about x, wheel 3 at x = -L the rest.
  EXPECT_NEAR(loads.normal_N.sum(), 450.0, 1e-9);
  EXPECT_NEAR(-kL * loads.normal_N(2), 450.0 * -0.05, 1e-9);
  EXPECT_NEAR(loads.normal_N(1), loads.normal_N(3), 1e-9);
  // The lifted wheel gets no torque under min-max; f_d is still reproduced.
  const TorqueAllocator alloc(wheels);
  const Eigen::Vector3d f(8.0, -5.0, 1.0);
  const AllocationResult mm = alloc.allocate(Allocation::kMinMax, f, 0.3, loads.normal_N, 0.5, 1.0);
  EXPECT_EQ(mm.tau_Nm(0), 0.0);
  const Eigen::Matrix<double, 4, 3> J = data::paperJacobianWorld(kR, kL, 0.3);
  EXPECT_LT((J.transpose() * mm.tau_Nm - f).norm(), 1e-12);
  const Eigen::Vector4d C = alloc.frictionCapacity(loads.normal_N, 0.5);
  EXPECT_TRUE(std::isfinite(peakUtilisation(mm.tau_Nm, C)));
  EXPECT_TRUE(std::isinf(peakUtilisation(alloc.leastNorm(f, 0.3), C)));
  EXPECT_THROW(
      alloc.allocate(Allocation::kMinMax, f, 0.3, Eigen::Vector4d(0, 100, 0, 100), 0.5, 1.0),
      std::invalid_argument);
  EXPECT_THROW(
      alloc.allocate(Allocation::kPaper, f, 0.3, Eigen::Vector4d(-1, 100, 100, 100), 0.5, 1.0),
      std::invalid_argument);
  s.floor_height_m.setZero();
  s.p_com_body_m = Eigen::Vector2d(0.3, 0.0);  // beyond wheel 1: wheel 3 lifts, then it tips
  EXPECT_THROW(wheelNormalLoads(wheels, s), std::invalid_argument);
  s = Suspension{};
  EXPECT_THROW(wheelNormalLoads(wheels, s), std::invalid_argument);  // zero weight
}

// Eq. (6) by hand, with the heading error wrapped, and the step reproduces f_d through J^T.
TEST(TorqueControl, ForceCommandIsEq6) {
  const double pi = std::numbers::pi;
  ForceGains g{{45.0, 45.0, 1.8}, {400.0, 400.0, 50.0}, {80.0, 80.0, 10.0}};
  ReferenceSample ref;
  ref.x_world = Eigen::Vector3d(1.0, 2.0, pi - 0.05);
  ref.xd_world = Eigen::Vector3d(0.1, -0.2, 0.3);
  ref.xdd_world = Eigen::Vector3d(0.5, 0.0, -1.0);
  const Eigen::Vector3d x(0.99, 2.02, -pi + 0.05), xd(0.12, -0.2, 0.0);
  const Eigen::Vector3d expected(45 * 0.5 + 80 * -0.02 + 400 * 0.01, 0 + 0 + 400 * -0.02,
                                 1.8 * -1.0 + 10 * 0.3 + 50 * -0.1);
  EXPECT_LT((forceCommand(g, ref, x, xd) - expected).norm(), 1e-9);
  TorqueController ctrl(data::paperLayout(kR, kL), {g, Allocation::kPaper, 0.5, 2.0});
  EXPECT_THROW(ctrl.step(ref, x, xd), std::logic_error);  // loads not set
  ctrl.setNormalLoads(Eigen::Vector4d(130, 100, 110, 110));
  const AllocationResult r = ctrl.step(ref, x, xd);
  EXPECT_NE(r.alpha_Nm, 0.0);
  const Eigen::Matrix<double, 4, 3> J = data::paperJacobianWorld(kR, kL, x.z());
  EXPECT_LT((J.transpose() * r.tau_Nm - expected).norm(), 1e-9);
  EXPECT_EQ(parseAllocation("minmax"), Allocation::kMinMax);
  EXPECT_THROW(parseAllocation("max"), std::invalid_argument);
  EXPECT_THROW(TorqueController(data::paperLayout(kR, kL), {g, Allocation::kPaper, 0.0, 2.0}),
               std::invalid_argument);
}

// Per-allocation traction limit: a force command beyond the friction capacity is scaled down
// along its own direction until the allocation's peak utilisation equals the limit; below it
// nothing changes.
TEST(TorqueControl, TractionLimitScalesTheForceCommand) {
  const ForceGains g{{45.0, 45.0, 1.8}, {400.0, 400.0, 50.0}, {80.0, 80.0, 10.0}};
  ReferenceSample ref;
  ref.xdd_world = Eigen::Vector3d(3.0, 1.0, 0.5);  // 135 N along x: beyond mu N on two wheels
  const Eigen::Vector4d N(140, 90, 100, 110);
  for (Allocation a : {Allocation::kLeastNorm, Allocation::kMinMax}) {
    TorqueControlConfig c{g, a, 0.2, 2.0, 0.9, ForceLimit::kPerAllocation};
    TorqueController limited(data::paperLayout(kR, kL), c);
    c.max_utilisation = 0.0;
    TorqueController free(data::paperLayout(kR, kL), c);
    limited.setNormalLoads(N);
    free.setNormalLoads(N);
    const Eigen::Vector3d x = Eigen::Vector3d::Zero();
    const AllocationResult rl = limited.step(ref, x, x), rf = free.step(ref, x, x);
    const Eigen::Vector4d cap = limited.allocator().frictionCapacity(N, 0.2);
    EXPECT_GT(peakUtilisation(rf.tau_Nm, cap), 1.0) << allocationName(a);
    EXPECT_NEAR(peakUtilisation(rl.tau_Nm, cap), 0.9, 1e-12) << allocationName(a);
    const Eigen::Matrix<double, 4, 3> J = data::paperJacobianWorld(kR, kL, 0.0);
    const Eigen::Vector3d f_l = J.transpose() * rl.tau_Nm, f_f = J.transpose() * rf.tau_Nm;
    EXPECT_LT((f_l.normalized() - f_f.normalized()).norm(), 1e-12) << allocationName(a);
    EXPECT_LT(f_l.norm(), f_f.norm());
    ref.xdd_world *= 0.01;  // well inside the capacity: unchanged
    EXPECT_LT((limited.step(ref, x, x).tau_Nm - free.step(ref, x, x).tau_Nm).norm(), 1e-15);
    ref.xdd_world *= 100.0;
  }
  EXPECT_THROW(TorqueController(data::paperLayout(kR, kL), {g, Allocation::kLeastNorm, 0.5, 2.0, -1.0}),
               std::invalid_argument);
}

// Shared force limit: where the limit binds, every allocation delivers the force least-norm
// admits (J^T tau equal), none plans above the limit, min-max plans no higher than least-norm;
// per-allocation, min-max admits at least as much force (more where the loads let it).
TEST(TorqueControl, SharedForceLimitGivesEveryAllocationTheSameForce) {
  const ForceGains g{{45.0, 45.0, 1.8}, {400.0, 400.0, 50.0}, {80.0, 80.0, 10.0}};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), load(20.0, 200.0);
  const auto wheels = data::paperLayout(kR, kL);
  const double kU = 0.9, kMu = 0.2;
  int binding = 0, more_force = 0;
  for (int trial = 0; trial < 300; ++trial) {
    ReferenceSample ref;
    ref.xdd_world = Eigen::Vector3d(3 * u(rng), 3 * u(rng), 4 * u(rng));
    const Eigen::Vector3d x(0.01 * u(rng), 0.01 * u(rng), 3 * u(rng)), xd = Eigen::Vector3d::Zero();
    const Eigen::Vector4d N(load(rng), load(rng), load(rng), load(rng));
    const Eigen::Matrix<double, 4, 3> J = data::paperJacobianWorld(kR, kL, x.z());
    std::vector<Eigen::Vector4d> tau;
    for (ForceLimit mode : {ForceLimit::kShared, ForceLimit::kPerAllocation})
      for (Allocation a : {Allocation::kLeastNorm, Allocation::kPaper, Allocation::kMinMax}) {
        TorqueController c(wheels, {g, a, kMu, 5.0, kU, mode});
        c.setNormalLoads(N);
        tau.push_back(c.step(ref, x, xd).tau_Nm);
      }
    const TorqueAllocator alloc(wheels);
    const Eigen::Vector4d C = alloc.frictionCapacity(N, kMu);
    const Eigen::Vector3d f_ln = J.transpose() * tau[0];
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((J.transpose() * tau[static_cast<size_t>(k)] - f_ln).norm(), 1e-9 * (1 + f_ln.norm()));
      EXPECT_LE(peakUtilisation(tau[static_cast<size_t>(k)], C), kU * (1 + 1e-12));
      EXPECT_LE(peakUtilisation(tau[static_cast<size_t>(k + 3)], C), kU * (1 + 1e-12));
    }
    EXPECT_LE(peakUtilisation(tau[2], C), peakUtilisation(tau[0], C) * (1 + 1e-12));
    EXPECT_LT((tau[3] - tau[0]).norm(), 1e-12);  // least-norm: both modes are the same
    const Eigen::Vector3d f_mm = J.transpose() * tau[5];
    EXPECT_GE(f_mm.norm(), f_ln.norm() * (1 - 1e-12));
    if (peakUtilisation(tau[0], C) > kU * (1 - 1e-9)) ++binding;
    if (f_mm.norm() > 1.01 * f_ln.norm()) ++more_force;
  }
  EXPECT_GT(binding, 150);
  EXPECT_GT(more_force, 100);
  EXPECT_EQ(parseForceLimit("per-allocation"), ForceLimit::kPerAllocation);
  EXPECT_THROW(parseForceLimit("each"), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::controller
