// One control step of the controller module: reference sample and estimate in, wheel commands
// out. Torque control (Eq. (6) + allocation, Eq. (11)/(13)) for each allocation, against a peer
// doing the same allocation with an Eigen JacobiSVD pseudo-inverse and kernel of J^T per step;
// and position control (Eq. (3) + (4)).
//   build/bin/bench_controller --benchmark_repetitions=5 --benchmark_report_aggregates_only

#include <omniloc/controller/allocation.h>
#include <omniloc/controller/position_control.h>
#include <omniloc/controller/statics.h>
#include <omniloc/controller/torque_control.h>
#include <omniloc/controller/trajectory.h>

#include <Eigen/SVD>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

namespace omniloc::controller {
namespace {

constexpr double kR = 0.1, kL = 0.25, kDt = 0.001;

struct Fixture {
  Path path = paperExp2();
  std::vector<Eigen::Vector3d> x, xd;  // estimates: reference plus noise
  Eigen::Vector4d normal_N;
  ForceGains gains{{45.0, 45.0, 1.8}, {400.0, 400.0, 50.0}, {80.0, 80.0, 10.0}};

  Fixture() {
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(0.0, 1.0);
    for (int k = 0; k < 1024; ++k) {
      const ReferenceSample r = path.sample(k * path.duration_s() / 1024);
      x.push_back(r.x_world +
                  Eigen::Vector3d(0.002 * noise(rng), 0.002 * noise(rng), 0.01 * noise(rng)));
      xd.push_back(r.xd_world +
                   Eigen::Vector3d(0.01 * noise(rng), 0.01 * noise(rng), 0.02 * noise(rng)));
    }
    Suspension s;
    s.weight_N = 450.0;
    s.p_com_body_m = Eigen::Vector2d(0.05, -0.02);
    s.floor_height_m = Eigen::Vector4d(0.003, 0, 0, 0);
    normal_N = wheelNormalLoads(data::paperLayout(kR, kL), s).normal_N;
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

// The timed loop: one control step per iteration along the fixture's path.
void runTorqueSteps(benchmark::State& state, const Fixture& fx, TorqueController& ctrl) {
  double t = 0.0;
  size_t k = 0;
  for (auto _ : state) {
    const ReferenceSample ref = fx.path.sample(t);
    const AllocationResult r = ctrl.step(ref, fx.x[k], fx.xd[k]);
    benchmark::DoNotOptimize(r);
    t = t + kDt < fx.path.duration_s() ? t + kDt : 0.0;
    k = (k + 1) & 1023;
  }
}

void BM_TorqueStep(benchmark::State& state) {
  const Fixture& fx = fixture();
  const Allocation allocation = static_cast<Allocation>(state.range(0));
  TorqueController ctrl(data::paperLayout(kR, kL), {fx.gains, allocation, 0.5, 5.0});
  ctrl.setNormalLoads(fx.normal_N);
  runTorqueSteps(state, fx, ctrl);
  state.SetLabel(std::string(allocationName(allocation)));
}

// The step of `omniloc control --law torque`: traction limit 0.9 on mu = 0.2 (the `slippery`
// floor, where it binds), range(1) = 0 shared / 1 per-allocation force limit.
void BM_TorqueStepLimited(benchmark::State& state) {
  const Fixture& fx = fixture();
  const Allocation allocation = static_cast<Allocation>(state.range(0));
  const ForceLimit limit = state.range(1) == 0 ? ForceLimit::kShared : ForceLimit::kPerAllocation;
  TorqueController ctrl(data::paperLayout(kR, kL), {fx.gains, allocation, 0.2, 5.0, 0.9, limit});
  ctrl.setNormalLoads(fx.normal_N);
  runTorqueSteps(state, fx, ctrl);
  state.SetLabel(std::string(allocationName(allocation)) + " " + std::string(forceLimitName(limit)));
}

// Peer: J^{+T} f_d and n from a JacobiSVD of J(phi)^T every step, then the same alpha rule.
void BM_TorqueStepSvdPeer(benchmark::State& state) {
  const Fixture& fx = fixture();
  const Allocation allocation = static_cast<Allocation>(state.range(0));
  const TorqueAllocator alloc(data::paperLayout(kR, kL));
  const Eigen::Vector4d capacity = alloc.frictionCapacity(fx.normal_N, 0.5);
  double t = 0.0;
  size_t k = 0;
  for (auto _ : state) {
    const ReferenceSample ref = fx.path.sample(t);
    const Eigen::Vector3d f_d = forceCommand(fx.gains, ref, fx.x[k], fx.xd[k]);
    const Eigen::Matrix<double, 3, 4> Jt =
        data::paperJacobianWorld(kR, kL, fx.x[k].z()).transpose();
    const Eigen::JacobiSVD<Eigen::Matrix<double, 3, 4>> svd(
        Jt, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector4d tau0 = svd.solve(f_d);
    Eigen::Vector4d n = svd.matrixV().col(3);
    if (n(0) < 0) n = -n;
    double alpha = 0.0;
    if (allocation == Allocation::kPaper) alpha = alloc.paperAlpha(tau0, fx.normal_N, 5.0);
    if (allocation == Allocation::kMinMax) alpha = alloc.minMaxAlpha(tau0, capacity);
    const Eigen::Vector4d tau = tau0 + alpha * n;
    benchmark::DoNotOptimize(tau);
    t = t + kDt < fx.path.duration_s() ? t + kDt : 0.0;
    k = (k + 1) & 1023;
  }
  state.SetLabel(std::string(allocationName(allocation)));
}

void BM_PositionStep(benchmark::State& state) {
  const Fixture& fx = fixture();
  data::Platform platform;
  platform.wheel_radius_m = kR;
  platform.half_base_m = kL;
  platform.gear_ratio = 20.0;
  PositionController ctrl(platform, {0.5, 0.01, 2.0, 1.0, 0.5});
  double t = 0.0;
  size_t k = 0;
  for (auto _ : state) {
    const ReferenceSample ref = fx.path.sample(t);
    const Eigen::VectorXd tau = ctrl.update(ref.x_world, ref.xd_world, fx.x[k], fx.xd[k], kDt);
    benchmark::DoNotOptimize(tau.data());
    t = t + kDt < fx.path.duration_s() ? t + kDt : 0.0;
    k = (k + 1) & 1023;
  }
}

void BM_PathSample(benchmark::State& state) {
  const Fixture& fx = fixture();
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(fx.path.sample(t));
    t = t + kDt < fx.path.duration_s() ? t + kDt : 0.0;
  }
}

#define OMNILOC_ALLOCATIONS ->Arg(0)->Arg(1)->Arg(2)
BENCHMARK(BM_TorqueStep) OMNILOC_ALLOCATIONS;
BENCHMARK(BM_TorqueStepLimited)->ArgsProduct({{0, 1, 2}, {0, 1}});
BENCHMARK(BM_TorqueStepSvdPeer) OMNILOC_ALLOCATIONS;
BENCHMARK(BM_PositionStep);
BENCHMARK(BM_PathSample);

}  // namespace
}  // namespace omniloc::controller
