// Speed of the robot model: forward kinematics, analytic IK (all solutions, FK-verified) and the full
// self-collision check (arm, sensing unit, mobile base, chamber walls). Inputs are precomputed and cycled.
#include <benchmark/benchmark.h>

#include <random>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/robot/collision_model.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {
namespace {

constexpr int kInputs = 4096;
const std::string kRobotYaml = packageDir() + "/config/robot.yaml";

std::vector<JointVector> randomConfigurations(const JointLimits& ranges, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<JointVector> out(kInputs);
  for (JointVector& q : out) {
    for (int j = 0; j < kNumJoints; ++j) q[j] = ranges.lower[j] + u(rng) * (ranges.upper[j] - ranges.lower[j]);
  }
  return out;
}

/// The shipped robot configuration and the collision model of its URDF.
Result<std::pair<RobotConfig, CollisionModel>> loadRobot() {
  auto config = loadRobotConfigFile(kRobotYaml);
  if (!config) return Error{config.error()};
  auto model = CollisionModel::fromUrdfFile(config->urdf_path);
  if (!model) return Error{model.error()};
  return std::make_pair(std::move(*config), std::move(*model));
}

JointLimits fullCircle() {
  JointLimits limits;
  limits.lower.setConstant(-M_PI);
  limits.upper.setConstant(M_PI);
  return limits;
}

void BM_Forward(benchmark::State& state) {
  const UrKinematics k;
  const auto qs = randomConfigurations(fullCircle(), 1);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(k.forward(qs[i++ % kInputs]));
  }
}
BENCHMARK(BM_Forward);

void BM_ForwardAll(benchmark::State& state) {
  const UrKinematics k;
  const auto qs = randomConfigurations(fullCircle(), 2);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(k.forwardAll(qs[i++ % kInputs]));
  }
}
BENCHMARK(BM_ForwardAll);

/// All analytic solutions, each FK-verified, one variant per solution (limits [-pi, pi]).
void BM_InverseAllSolutions(benchmark::State& state) {
  const UrKinematics k;
  const JointLimits limits = fullCircle();
  std::vector<Isometry> poses;
  for (const JointVector& q : randomConfigurations(limits, 3)) poses.push_back(k.forward(q));
  size_t i = 0;
  size_t solutions = 0;
  for (auto _ : state) {
    auto result = k.inverse(poses[i++ % kInputs], limits);
    solutions += result.ok() ? result->size() : 0;
    benchmark::DoNotOptimize(result);
  }
  state.counters["solutions"] = benchmark::Counter(static_cast<double>(solutions), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_InverseAllSolutions);

/// As above with the UR10's +-2 pi limits: every solution unrolled into its 2^6 variants.
void BM_InverseUnrolledTwoPi(benchmark::State& state) {
  const UrKinematics k;
  const JointLimits limits;
  std::vector<Isometry> poses;
  for (const JointVector& q : randomConfigurations(fullCircle(), 4)) poses.push_back(k.forward(q));
  size_t i = 0;
  size_t solutions = 0;
  for (auto _ : state) {
    auto result = k.inverse(poses[i++ % kInputs], limits);
    solutions += result.ok() ? result->size() : 0;
    benchmark::DoNotOptimize(result);
  }
  state.counters["solutions"] = benchmark::Counter(static_cast<double>(solutions), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_InverseUnrolledTwoPi);

/// Self-collision check (moving boxes against each other and against the fixed chamber boxes) for configurations
/// drawn from the roadmap sampling ranges of config/robot.yaml, as the roadmap build uses it.
void BM_SelfCollisionCheck(benchmark::State& state) {
  auto loaded = loadRobot();
  if (!loaded) {
    state.SkipWithError(loaded.error().c_str());
    return;
  }
  const auto& [config, model] = *loaded;
  const auto qs = randomConfigurations(config.sampling, 5);
  size_t i = 0;
  size_t collisions = 0;
  for (auto _ : state) {
    const bool hit = model.inSelfCollision(qs[i++ % kInputs]);
    collisions += hit;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["colliding"] = benchmark::Counter(static_cast<double>(collisions), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SelfCollisionCheck);

/// Worst case: collision-free configurations only, so every checked pair is tested.
void BM_SelfCollisionCheckFreeOnly(benchmark::State& state) {
  auto loaded = loadRobot();
  if (!loaded) {
    state.SkipWithError(loaded.error().c_str());
    return;
  }
  const auto& [config, model] = *loaded;
  std::vector<JointVector> free;
  for (const JointVector& q : randomConfigurations(config.sampling, 6)) {
    if (!model.inSelfCollision(q)) free.push_back(q);
  }
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.inSelfCollision(free[i++ % free.size()]));
  }
}
BENCHMARK(BM_SelfCollisionCheckFreeOnly);

void BM_ObbIntersects(benchmark::State& state) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Obb> boxes(kInputs);
  for (Obb& b : boxes) {
    b.center = Eigen::Vector3d(u(rng), u(rng), u(rng));
    b.axes = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    b.half_extents_m = Eigen::Vector3d(0.3 + 0.2 * u(rng), 0.3 + 0.2 * u(rng), 0.3 + 0.2 * u(rng));
  }
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(intersects(boxes[i % kInputs], boxes[(i + 1) % kInputs]));
    ++i;
  }
}
BENCHMARK(BM_ObbIntersects);

}  // namespace
}  // namespace leaf_probe

BENCHMARK_MAIN();
