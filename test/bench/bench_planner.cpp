// PRMCE scenario benchmark (paper-like: four pots in a row, plants ~0.28 m tall, moves between probe-like goals
// above the canopy) with OMPL RRTConnect, PRM and LazyPRM on the very same validity checker and edge test.
//   bench_planner [--quick] [--json FILE] [--queries N] [--nodes N] [--neighbours K] [--seed S] [--variants]
//                 [--compare] [--roadmap-cache FILE]
#include <sys/resource.h>
#include <time.h>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>

#include "leaf_probe/common/json.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/prmce_planner.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;
using namespace leaf_probe;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kPotRadiusM = 0.14;
// online.corner_cutting_passes of session 4's config/planner.yaml (the --compare baseline).
constexpr int kSession4CornerPasses = 2;
constexpr double kPotHeightM = 0.20;
constexpr double kFloorZ = -0.55;
constexpr double kPlantHeightM = 0.28;
constexpr double kPotRowX = 0.85;
constexpr double kPotY[4] = {-0.45, -0.15, 0.15, 0.45};
constexpr double kLeafLengthM = 0.13;
constexpr double kLeafWidthM = 0.03;
constexpr int kElbowFrame = 2;  // DH frame 2 origin sits at the elbow joint
constexpr int kFlangeFrame = 6;

double ms(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
/// CPU time of this thread, ms: on a shared machine wall times include the time the thread waited for a core.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Stats {
  double median = 0, p95 = 0, mean = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p95 = v[std::min(v.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(v.size())))];
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}
Json json(const Stats& s) { return {{"median", s.median}, {"p95", s.p95}, {"mean", s.mean}}; }

// Synthetic plants: pot wall and soil disc, a stem, and elliptic leaves (0.13 x 0.03 m) fanning out and up.
std::vector<Eigen::Vector3d> makeScene(std::mt19937& rng) {
  std::vector<Eigen::Vector3d> pts;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double pot_top = kFloorZ + kPotHeightM;
  for (double y0 : kPotY) {
    const Eigen::Vector3d base(kPotRowX, y0, kFloorZ);
    for (double z = kFloorZ; z <= pot_top; z += 0.01) {
      for (double a = 0; a < 2 * M_PI; a += 0.01 / kPotRadiusM) {
        pts.push_back(base + Eigen::Vector3d(kPotRadiusM * std::cos(a), kPotRadiusM * std::sin(a), z - kFloorZ));
      }
    }
    for (double r = 0; r < kPotRadiusM; r += 0.01) {
      for (double a = 0; a < 2 * M_PI; a += 0.01 / std::max(r, 0.01)) {
        pts.emplace_back(base.x() + r * std::cos(a), base.y() + r * std::sin(a), pot_top);
      }
    }
    for (double z = pot_top; z < pot_top + kPlantHeightM * 0.8; z += 0.005) pts.emplace_back(base.x(), base.y(), z);
    const int leaves = 10;
    for (int l = 0; l < leaves; ++l) {
      const double h = pot_top + 0.06 + (kPlantHeightM - 0.10) * u(rng);  // attachment height
      const double yaw = 2 * M_PI * u(rng);
      const double pitch = (10.0 + 40.0 * u(rng)) * M_PI / 180.0;  // leaves rise towards the tip
      const Eigen::Vector3d dir(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
      const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(dir).normalized();
      const Eigen::Vector3d root(base.x(), base.y(), h);
      for (double s = 0; s <= kLeafLengthM; s += 0.003) {
        const double half_w = 0.5 * kLeafWidthM * std::sin(M_PI * s / kLeafLengthM);
        for (double w = -half_w; w <= half_w; w += 0.003) {
          Eigen::Vector3d p = root + s * dir + w * side;
          p.z() = std::min(p.z(), pot_top + kPlantHeightM);  // canopy top near z = -0.07
          pts.push_back(p);
        }
      }
    }
  }
  return pts;
}

// Probe-like goals: the probe tip 3..15 cm above the canopy over a plant, probe axis within 30 deg of straight
// down, any rotation about it; analytic IK, inside the roadmap's sampling ranges, free against the exact OBBs.
std::vector<JointVector> makeGoals(const CollisionModelArm& arm, const JointLimits& sampling,
                                   const ObstaclePoints& obstacles, const PrmcePlanner& planner,
                                   const Eigen::Vector3d& tip_in_flange, int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<JointVector> goals;
  std::vector<Obb> boxes;
  const UrKinematics& kin = arm.model().kinematics();
  int attempts = 0;
  while (static_cast<int>(goals.size()) < count && attempts++ < count * 200) {
    const double y0 = kPotY[static_cast<size_t>(attempts) % 4];
    const double r = 0.12 * std::sqrt(u(rng)), a = 2 * M_PI * u(rng);
    const Eigen::Vector3d tip(kPotRowX + r * std::cos(a), y0 + r * std::sin(a),
                              kFloorZ + kPotHeightM + kPlantHeightM + 0.03 + 0.12 * u(rng));
    const double tilt = (30.0 * M_PI / 180.0) * std::sqrt(u(rng)), tilt_dir = 2 * M_PI * u(rng);
    const Eigen::Vector3d approach =
        Eigen::Vector3d(std::sin(tilt) * std::cos(tilt_dir), std::sin(tilt) * std::sin(tilt_dir), -std::cos(tilt));
    Isometry T_base_tip = Isometry::Identity();
    T_base_tip.linear() = (Eigen::AngleAxisd(2 * M_PI * u(rng), approach) *
                           Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), approach))
                              .toRotationMatrix();
    T_base_tip.translation() = tip;
    Isometry T_flange_tip = Isometry::Identity();
    T_flange_tip.translation() = tip_in_flange;
    const Isometry T_base_flange = T_base_tip * T_flange_tip.inverse();
    auto solutions = kin.inverse(T_base_flange, sampling);
    if (!solutions) continue;
    std::vector<Obb> tmp;
    for (const JointVector& q : *solutions) {
      if (!sampling.contains(q) || arm.inSelfCollision(q)) continue;
      arm.boxesInBase(q, boxes);
      bool hit = false;
      for (const Obb& b : boxes) hit = hit || obstacles.anyInside(b);
      if (hit || !planner.checker().configFree(q, planner.occupancy(), tmp)) continue;
      goals.push_back(q);
      break;
    }
  }
  return goals;
}

class EdgeMotionValidator : public ob::MotionValidator {
 public:
  EdgeMotionValidator(const ob::SpaceInformationPtr& si, const PrmcePlanner& planner)
      : ob::MotionValidator(si), planner_(planner) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    std::vector<Obb> scratch;
    const bool ok = planner_.checker().checkEdge(toJoints(s1), toJoints(s2), planner_.occupancy(), scratch) ==
                    EdgeChecker::Verdict::kFree;
    if (ok)
      ++valid_;
    else
      ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2, std::pair<ob::State*, double>& last_valid) const override {
    const bool ok = checkMotion(s1, s2);
    if (!ok) {
      if (last_valid.first) si_->copyState(last_valid.first, s1);
      last_valid.second = 0.0;
    }
    return ok;
  }
  static JointVector toJoints(const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = v->values[j];
    return q;
  }

 private:
  const PrmcePlanner& planner_;
};

struct PeerResult {
  std::vector<double> total_ms;
  std::vector<double> tool_per_query;  // NaN where the peer failed
  int successes = 0, queries = 0, collisions = 0;
  std::vector<double> tool_m;
};

PeerResult runPeer(const std::string& name, const CollisionModelArm& arm, const PrmcePlanner& planner,
                   const JointLimits& sampling, const std::vector<std::pair<JointVector, JointVector>>& queries,
                   double time_limit_s, const ObstaclePoints& obstacles, const Eigen::Vector3d& tip) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(kNumJoints);
  ob::RealVectorBounds bounds(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    bounds.setLow(static_cast<unsigned>(j), sampling.lower[j]);
    bounds.setHigh(static_cast<unsigned>(j), sampling.upper[j]);
  }
  space->setBounds(bounds);
  og::SimpleSetup ss(space);
  std::vector<Obb> scratch;
  ss.setStateValidityChecker([&](const ob::State* s) {
    const JointVector q = EdgeMotionValidator::toJoints(s);
    return !arm.inSelfCollision(q) && planner.checker().configFree(q, planner.occupancy(), scratch);
  });
  ob::SpaceInformationPtr si = ss.getSpaceInformation();
  si->setMotionValidator(std::make_shared<EdgeMotionValidator>(si, planner));
  ob::PlannerPtr p;
  if (name == "RRTConnect") {
    p = std::make_shared<og::RRTConnect>(si);
  } else if (name == "PRM") {
    auto prm = std::make_shared<og::PRM>(si);
    prm->setMaxNearestNeighbors(20);
    p = prm;
  } else {
    p = std::make_shared<og::LazyPRM>(si);
  }
  ss.setPlanner(p);
  ss.setup();
  PathValidator validator(arm);
  PeerResult out;
  for (const auto& [a, b] : queries) {
    ob::ScopedState<> start(space), goal(space);
    for (int j = 0; j < kNumJoints; ++j) {
      start[static_cast<unsigned>(j)] = a[j];
      goal[static_cast<unsigned>(j)] = b[j];
    }
    // Multi-query planners keep their roadmap between queries (the scene does not change); RRTConnect starts fresh.
    if (name == "RRTConnect")
      ss.clear();
    else {
      ss.getPlanner()->clearQuery();
      ss.getProblemDefinition()->clearSolutionPaths();
    }
    ss.setStartAndGoalStates(start, goal);
    const Clock::time_point t0 = Clock::now();
    const ob::PlannerStatus status = ss.solve(time_limit_s);
    const bool exact = status == ob::PlannerStatus::EXACT_SOLUTION;
    if (exact) ss.simplifySolution(time_limit_s);
    out.total_ms.push_back(ms(t0));
    ++out.queries;
    out.tool_per_query.push_back(std::numeric_limits<double>::quiet_NaN());
    if (!exact) continue;
    ++out.successes;
    std::vector<JointVector> path;
    for (const ob::State* s : ss.getSolutionPath().getStates()) path.push_back(EdgeMotionValidator::toJoints(s));
    out.collisions += !validator.validate(path, obstacles).ok();
    out.tool_m.push_back(pointTravel(arm, path, kFlangeFrame, tip));
    out.tool_per_query.back() = out.tool_m.back();
  }
  return out;
}

long peakRssBytes() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss * 1024L;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string json_file;
  int queries = -1, nodes = -1, neighbours = -1, peer_queries = -1, corner_passes = -1, farthest = -1;
  bool variants = false, compare = false;
  uint64_t seed = 1;
  std::string roadmap_cache;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (arg == "--quick")
      quick = true;
    else if (arg == "--json")
      json_file = next();
    else if (arg == "--queries")
      queries = std::stoi(next());
    else if (arg == "--peer-queries")
      peer_queries = std::stoi(next());
    else if (arg == "--nodes")
      nodes = std::stoi(next());
    else if (arg == "--neighbours")
      neighbours = std::stoi(next());
    else if (arg == "--seed")
      seed = std::stoull(next());
    else if (arg == "--corner-passes")
      corner_passes = std::stoi(next());
    else if (arg == "--farthest-shortcut")
      farthest = std::stoi(next());
    else if (arg == "--variants")
      variants = true;
    else if (arg == "--compare")
      compare = true;
    else if (arg == "--roadmap-cache")
      roadmap_cache = next();
    else {
      std::cerr << "usage: bench_planner [--quick] [--json FILE] [--queries N] [--peer-queries N] [--nodes N] "
                   "[--neighbours K] [--seed S] [--corner-passes N] [--farthest-shortcut 0|1] [--variants] "
                   "[--compare] [--roadmap-cache FILE]\n";
      return 2;
    }
  }
  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
  const std::string src = packageDir();
  auto config = loadPlannerConfigFile(src + "/config/planner.yaml");
  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(src + "/config/robot.yaml", &robot);
  if (!config || !arm) {
    std::cerr << "bench_planner: " << (config ? arm.error() : config.error()) << "\n";
    return 1;
  }
  RoadmapBuildConfig build = config->roadmap;
  build.sample_lower_rad = robot.sampling.lower;
  build.sample_upper_rad = robot.sampling.upper;
  build.nodes = nodes > 0 ? nodes : (quick ? 1000 : 5000);
  build.neighbours = neighbours > 0 ? neighbours : (quick ? 15 : 20);
  build.seed = seed;
  if (queries < 0) queries = quick ? 200 : 1000;
  if (peer_queries < 0) peer_queries = quick ? 15 : 100;
  const double peer_time_s = quick ? 0.3 : 1.0;

  // Offline: build, save, load. With --roadmap-cache FILE, a file with the right hash is loaded instead of built
  // (build time and file size are then those of the cached file; a missing or refused file is built and saved).
  Result<Roadmap> built = Error{"not built"};
  if (!roadmap_cache.empty()) {
    built = loadRoadmap(roadmap_cache, roadmapHash(**arm, build), rebuildCommand(build, roadmap_cache));
    if (!built) std::cerr << built.error() << "\n";
  }
  if (!built) {
    std::cerr << "building roadmap N=" << build.nodes << " K=" << build.neighbours << "\n";
    built = buildRoadmap(**arm, build, stderrProgressBar());
    if (built && !roadmap_cache.empty()) {
      if (Status s = saveRoadmap(*built, roadmap_cache); !s) std::cerr << s.error() << "\n";
    }
  }
  if (!built) {
    std::cerr << "bench_planner: " << built.error() << "\n";
    return 1;
  }
  const std::string file = (std::filesystem::temp_directory_path() / "bench_planner_roadmap.bin").string();
  if (Status s = saveRoadmap(*built, file); !s) {
    std::cerr << s.error() << "\n";
    return 1;
  }
  const double build_s = built->stats.build_s;
  const size_t num_nodes = built->nodes.size(), num_edges = built->edges.size();
  built = Error{"released"};
  const uintmax_t file_bytes = std::filesystem::file_size(file);
  Clock::time_point t0 = Clock::now();
  Result<Roadmap> loaded = loadRoadmap(file, roadmapHash(**arm, build), rebuildCommand(build, file));
  const double load_s = ms(t0) / 1000.0;
  if (!loaded) {
    std::cerr << loaded.error() << "\n";
    return 1;
  }
  std::filesystem::remove(file);
  PlannerOnlineConfig online = config->online;
  if (corner_passes >= 0) online.corner_cutting_passes = corner_passes;
  if (farthest >= 0) online.farthest_shortcut = farthest != 0;
  PrmcePlanner planner(**arm, std::move(loaded).value(), online);

  // Blocking 5000 occupied cells (random distinct cells), then the scene.
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::vector<uint32_t> cells(planner.occupancy().geometry().numCells());
  for (uint32_t c = 0; c < cells.size(); ++c) cells[c] = c;
  std::shuffle(cells.begin(), cells.end(), rng);
  cells.resize(std::min<size_t>(5000, cells.size()));
  // First (cold caches) and the median of repeats.
  std::vector<double> block_times, unblock_times;
  size_t blocked_by_5000 = 0;
  for (int rep = 0; rep < 7; ++rep) {
    t0 = Clock::now();
    planner.addOccupiedCells(cells);
    block_times.push_back(ms(t0));
    blocked_by_5000 = planner.numBlockedEdges();
    t0 = Clock::now();
    planner.clearCells(cells);
    unblock_times.push_back(ms(t0));
  }
  const double block_first_ms = block_times.front();
  const double block_ms = stats(block_times).median, unblock_ms = stats(unblock_times).median;
  planner.clearOccupancy();

  const std::vector<Eigen::Vector3d> scene = makeScene(rng);
  t0 = Clock::now();
  const PointInsertStats ins = planner.addObstaclePoints(scene);
  const double scene_ms = ms(t0);
  const ObstaclePoints obstacles(scene);
  std::cerr << "scene: " << scene.size() << " points, " << planner.occupancy().numOccupied() << " occupied cells, "
            << ins.outside_grid << " outside the grid, " << planner.numBlockedEdges() << " of " << num_edges
            << " edges blocked\n";

  const std::vector<JointVector> goals =
      makeGoals(**arm, robot.sampling, obstacles, planner, config->tool_point_in_flange_m, queries + 1, rng);
  if (goals.size() < 2) {
    std::cerr << "bench_planner: could not generate probe goals\n";
    return 1;
  }
  std::vector<std::pair<JointVector, JointVector>> moves;
  for (size_t i = 0; i + 1 < goals.size(); ++i) moves.emplace_back(goals[i], goals[i + 1]);

  // Ours.
  PathValidator validator(**arm);
  std::vector<double> checks, cached_checks;
  std::vector<double> total, total_cpu, connect, search, smoothing, tool, elbow, tool_per_query, motion, waypoints;
  int successes = 0, collisions = 0, direct = 0;
  std::map<std::string, int> failures;
  for (const auto& [a, b] : moves) {
    const double cpu0 = threadCpuMs();
    const PlanResult r = planner.plan(a, b);
    total_cpu.push_back(threadCpuMs() - cpu0);
    if (std::getenv("BENCH_SLOW") && total_cpu.back() > std::atof(std::getenv("BENCH_SLOW"))) {
      std::cerr << "slow: " << total_cpu.back() << " ms CPU, " << r.total_ms << " ms, " << toString(r.status)
                << (r.direct ? " direct" : "") << ", edge checks " << r.edge_checks << " (cached " << r.cached_checks
                << ")"
                << ", connect " << r.connect_ms << " search " << r.search_ms << " smoothing " << r.smoothing_ms
                << ", waypoints " << r.roadmap_waypoints << " -> " << r.path.size() << ", " << r.message
                << ", joint motion " << (b - a).cwiseAbs().sum() << " rad\n";
    }
    total.push_back(r.total_ms);
    checks.push_back(static_cast<double>(r.edge_checks));
    cached_checks.push_back(static_cast<double>(r.cached_checks));
    connect.push_back(r.connect_ms);
    search.push_back(r.search_ms);
    smoothing.push_back(r.smoothing_ms);
    tool_per_query.push_back(std::numeric_limits<double>::quiet_NaN());
    if (!r.ok()) {
      ++failures[toString(r.status)];
      if (std::getenv("BENCH_DIAG")) {
        const JointVector& q = r.status == PlanStatus::kStartNotConnected ? a : b;
        std::vector<std::pair<double, size_t>> d;
        for (size_t i = 0; i < planner.roadmap().nodes.size(); ++i)
          d.emplace_back((planner.roadmap().nodes[i] - q).norm(), i);
        std::sort(d.begin(), d.end());
        int occ = 0, self = 0, fre = 0;
        std::vector<Obb> sc;
        for (int i = 0; i < 20; ++i) {
          auto v = planner.checker().checkEdge(q, planner.roadmap().nodes[d[i].second], planner.occupancy(), sc);
          occ += v == EdgeChecker::Verdict::kOccupied;
          self += v == EdgeChecker::Verdict::kSelfCollision;
          fre += v == EdgeChecker::Verdict::kFree;
        }
        const Eigen::Vector3d tipq = (*arm)->framesInBase(q)[5] * config->tool_point_in_flange_m;
        std::cerr << "diag " << toString(r.status) << ": occupied " << occ << " self " << self << " free " << fre
                  << " nearest " << d[0].first << " tip z " << tipq.z() << "\n";
      }
      continue;
    }
    ++successes;
    direct += r.direct;
    const ValidationReport v = validator.validate(r.path, obstacles);
    if (!v.ok()) {
      ++collisions;
      std::cerr << "validator: " << (r.direct ? "direct" : "roadmap") << " path of " << r.path.size()
                << " waypoints: " << v.obstacle_collisions << " obstacle and " << v.self_collisions
                << " self-collision samples of " << v.samples << "\n";
    }
    tool.push_back(pointTravel(**arm, r.path, kFlangeFrame, config->tool_point_in_flange_m));
    elbow.push_back(pointTravel(**arm, r.path, kElbowFrame, Eigen::Vector3d::Zero()));
    tool_per_query.back() = tool.back();
    motion.push_back(pathTime(r.path, MotionLimits{}));  // waypoint to waypoint, rest to rest (the driver's movej)
    waypoints.push_back(static_cast<double>(r.path.size()));
  }
  const Stats tool_s = stats(tool), elbow_s = stats(elbow), total_s = stats(total);
  // What the segment cache adds to an occupancy rebuild as the job does it (clear, then every point again) once
  // the queries have filled it: the cache is re-counted on both calls.
  const size_t cached_segments = planner.numCachedSegments();
  t0 = Clock::now();
  planner.clearOccupancy();
  planner.addObstaclePoints(scene);
  const double rebuild_ms = ms(t0);
  const size_t cached_after_rebuild = planner.numCachedSegments();

  // --variants: the same moves on the same roadmap and scene with the online stages switched, side by side (thread
  // CPU time, waypoints, motion time, tool travel, validator collisions).
  Json variant_json = Json::object();
  if (variants) {
    struct Variant {
      const char* name;
      int corner_passes;
      bool farthest;
    };
    const Variant list[] = {{"paper_smoothing_only", 0, false},
                            {"corner_cutting", config->online.corner_cutting_passes, false},
                            {"farthest_shortcut", 0, true},
                            {"corner_cutting_and_farthest_shortcut", config->online.corner_cutting_passes, true}};
    for (const Variant& v : list) {
      PlannerOnlineConfig c = online;
      c.corner_cutting_passes = v.corner_passes;
      c.farthest_shortcut = v.farthest;
      PrmcePlanner p(**arm, planner.roadmap(), c);
      p.addObstaclePoints(scene);
      std::vector<double> cpu, wp, mot, tl;
      int bad = 0, ok = 0;
      for (const auto& [a, b] : moves) {
        const double cpu0 = threadCpuMs();
        const PlanResult r = p.plan(a, b);
        cpu.push_back(threadCpuMs() - cpu0);
        if (!r.ok()) continue;
        ++ok;
        bad += !validator.validate(r.path, obstacles).ok();
        wp.push_back(static_cast<double>(r.path.size()));
        mot.push_back(pathTime(r.path, MotionLimits{}));
        tl.push_back(pointTravel(**arm, r.path, kFlangeFrame, config->tool_point_in_flange_m));
      }
      const Stats cs = stats(cpu), ws = stats(wp), ms_ = stats(mot), ts = stats(tl);
      std::cerr << "variant " << v.name << ": cpu median " << cs.median << " p95 " << cs.p95 << " ms, waypoints mean "
                << ws.mean << ", motion mean " << ms_.mean << " s, tool mean " << ts.mean << " m, successes " << ok
                << ", validator collisions " << bad << "\n";
      variant_json[v.name] = {{"total_cpu_ms", json(cs)}, {"waypoints", json(ws)}, {"motion_s", json(ms_)},
                              {"tool_m", json(ts)},       {"successes", ok},       {"validator_collisions", bad}};
      collisions += bad;
    }
  }

  // --compare: the baseline (session 4's planner: boost::astar_search, the edge test without the early exit at
  // span middles, the farthest shortcut only after corner cutting, two corner-cutting passes), session 5's planner
  // (the paper's shortcut rule before the farthest shortcut, exact box tests without the world-axis range first, the
  // chain motion bound)
  // and the default planner on the same roadmap, scene and moves, interleaved move by move (the order rotating), so
  // that the load of a shared machine falls on both alike. Thread CPU time per query, path quality, and every path of
  // both validated; BENCH_SLOW=MS prints the default planner's queries above MS ms of CPU with the baseline's time.
  Json compare_json = Json::object();
  int compare_mismatches = 0, compare_collisions = 0;
  if (compare) {
    PlannerOnlineConfig previous = online;
    previous.edge_test_early_exit = false;
    previous.csr_search = false;
    previous.shortcut_before_cutting = false;
    previous.edge_test_range_first = false;
    previous.edge_test_dh_bound = false;
    previous.paper_shortcut_rule = true;
    previous.corner_cutting_passes = kSession4CornerPasses;
    struct Entry {
      const char* name;
      std::unique_ptr<PrmcePlanner> planner;
      std::vector<double> cpu, checks, cached, tool, motion, waypoints;
      int successes = 0;
    };
    // Session 5's planner: the paper's shortcut rule before the farthest shortcut, exact box tests without the
    // range first.
    PlannerOnlineConfig session5 = online;
    session5.paper_shortcut_rule = true;
    session5.edge_test_range_first = false;
    session5.edge_test_dh_bound = false;
    constexpr size_t kEntries = 3, kDefault = kEntries - 1;
    Entry list[kEntries] = {{"baseline_session4", nullptr, {}, {}, {}, {}, {}, {}, 0},
                            {"session5", nullptr, {}, {}, {}, {}, {}, {}, 0},
                            {"default", nullptr, {}, {}, {}, {}, {}, {}, 0}};
    const PlannerOnlineConfig& now = online;
    list[0].planner = std::make_unique<PrmcePlanner>(**arm, planner.roadmap(), previous);
    list[1].planner = std::make_unique<PrmcePlanner>(**arm, planner.roadmap(), session5);
    list[kDefault].planner = std::make_unique<PrmcePlanner>(**arm, planner.roadmap(), now);
    for (Entry& e : list) e.planner->addObstaclePoints(scene);
    const char* slow_env = std::getenv("BENCH_SLOW");
    for (size_t m = 0; m < moves.size(); ++m) {
      PlanResult results[kEntries];
      for (size_t k = 0; k < kEntries; ++k) {
        const size_t v = (m + k) % kEntries;
        const double cpu0 = threadCpuMs();
        results[v] = list[v].planner->plan(moves[m].first, moves[m].second);
        list[v].cpu.push_back(threadCpuMs() - cpu0);
        list[v].checks.push_back(static_cast<double>(results[v].edge_checks));
        list[v].cached.push_back(static_cast<double>(results[v].cached_checks));
        if (!results[v].ok()) continue;
        ++list[v].successes;
        list[v].tool.push_back(pointTravel(**arm, results[v].path, kFlangeFrame, config->tool_point_in_flange_m));
        list[v].motion.push_back(pathTime(results[v].path, MotionLimits{}));
        list[v].waypoints.push_back(static_cast<double>(results[v].path.size()));
      }
      if (results[kDefault].status != results[0].status || results[kDefault].path != results[0].path) {
        ++compare_mismatches;
        if (compare_mismatches <= 5) std::cerr << "compare: move " << m << ": the default planner differs\n";
      }
      for (size_t v = 1; v < kEntries; ++v) {
        if (results[v].ok()) compare_collisions += !validator.validate(results[v].path, obstacles).ok();
      }
      if (slow_env && list[kDefault].cpu.back() > std::atof(slow_env)) {
        const PlanResult& r = results[kDefault];
        std::cerr << "compare slow: move " << m << ": " << list[kDefault].cpu.back() << " ms CPU (baseline "
                  << list[0].cpu.back() << ", session 5 " << list[1].cpu.back() << "), " << toString(r.status)
                  << ", edge checks " << r.edge_checks << " (cached " << r.cached_checks << "), connect "
                  << r.connect_ms << " search " << r.search_ms << " smoothing " << r.smoothing_ms << ", waypoints "
                  << r.roadmap_waypoints << " -> " << r.path.size() << "\n";
      }
    }
    // (thread CPU time of the two updates) An occupancy update as the job did it (clear, every point again) and as it
    // does it now (setObstaclePoints: only the cells that differ), after the queries filled the cache: time and
    // verdicts kept. First the points of one plant (of four) added again 4 cm higher (a view that sees more of it),
    // then the scene back (the fusion replaces those points): cells added at one plant, then freed there.
    std::vector<Eigen::Vector3d> changed_scene(scene);
    for (const Eigen::Vector3d& p : scene) {
      if (p.y() < -0.3) changed_scene.push_back(p + Eigen::Vector3d(0.0, 0.0, 0.04));  // one plant seen higher
    }
    double refill_ms = 0.0, incremental_ms = 0.0;
    size_t refill_kept = 0, incremental_kept = 0;
    const size_t cached_before = list[kDefault].planner->numCachedSegments();
    {
      PrmcePlanner refill(**arm, planner.roadmap(), online), incremental(**arm, planner.roadmap(), online);
      // The same cache content in both: the default planner's moves again.
      for (PrmcePlanner* p : {&refill, &incremental}) {
        p->addObstaclePoints(scene);
        for (const auto& [a, b] : moves) p->plan(a, b);
      }
      const std::vector<Eigen::Vector3d>* updates[] = {&changed_scene, &scene};
      for (const std::vector<Eigen::Vector3d>* pts : updates) {
        double cpu0 = threadCpuMs();
        refill.clearOccupancy();
        refill.addObstaclePoints(*pts);
        refill.occupancy().countInRange(0, 0, 0, 0, 0, 0);  // the summed-volume table the next query would build
        refill_ms += threadCpuMs() - cpu0;
        cpu0 = threadCpuMs();
        incremental.setObstaclePoints(*pts);
        incremental.occupancy().countInRange(0, 0, 0, 0, 0, 0);
        incremental_ms += threadCpuMs() - cpu0;
        if (refill.occupancy().occupiedCells() != incremental.occupancy().occupiedCells() ||
            refill.numBlockedEdges() != incremental.numBlockedEdges()) {
          std::cerr << "compare: setObstaclePoints gives another occupancy than clear + refill\n";
          ++collisions;  // a wrong occupancy: fails the benchmark like a collision
        }
      }
      refill_kept = refill.numCachedSegments();
      incremental_kept = incremental.numCachedSegments();
      std::cerr << "compare: occupancy update (scene -> changed -> scene, " << cached_before
                << " cached segments): clear + refill " << refill_ms << " ms, " << refill_kept
                << " kept; setObstaclePoints " << incremental_ms << " ms, " << incremental_kept << " kept\n";
    }
    compare_json["update_clear_refill_ms"] = refill_ms;
    compare_json["update_incremental_ms"] = incremental_ms;
    compare_json["cached_segments_before_updates"] = cached_before;
    compare_json["kept_after_clear_refill"] = refill_kept;
    compare_json["kept_after_incremental"] = incremental_kept;
    for (size_t v = 0; v < kEntries; ++v) {
      const Stats cs = stats(list[v].cpu);
      std::cerr << "compare " << list[v].name << ": cpu median " << cs.median << " p95 " << cs.p95 << " mean "
                << cs.mean << " ms, edge checks mean " << stats(list[v].checks).mean << ", cached mean "
                << stats(list[v].cached).mean << ", successes " << list[v].successes << ", tool mean "
                << stats(list[v].tool).mean << " m, motion mean " << stats(list[v].motion).mean << " s, waypoints mean "
                << stats(list[v].waypoints).mean << "\n";
      compare_json[list[v].name] = {{"total_cpu_ms", json(cs)},
                                    {"edge_checks", json(stats(list[v].checks))},
                                    {"cached_checks", json(stats(list[v].cached))},
                                    {"successes", list[v].successes},
                                    {"tool_m", json(stats(list[v].tool))},
                                    {"motion_s", json(stats(list[v].motion))},
                                    {"waypoints", json(stats(list[v].waypoints))}};
    }
    compare_json["path_mismatches"] = compare_mismatches;
    compare_json["validator_collisions"] = compare_collisions;
    std::cerr << "compare: " << compare_mismatches << " moves differ from the baseline (" << compare_collisions
              << " validator collisions)\n";
    collisions += compare_collisions;
  }

  // Where a direct-path test goes: the whole EdgeChecker test against the scene, and its self-collision part alone
  // (the same test against an empty grid), on every move.
  // The self-collision part is also timed with the previous implementation (sample skipping by the pair gap),
  // on the same edges and sample counts, after checking that both give the same verdict.
  std::vector<double> direct_full_us, direct_self_us, direct_self_skipping_us;
  int self_verdict_mismatches = 0;
  {
    const OccupancyGrid empty(planner.occupancy().geometry());
    std::vector<Obb> scratch;
    const MotionBound& bound = planner.checker().motionBound();
    for (const auto& [a, b] : moves) {
      t0 = Clock::now();
      planner.checker().checkEdge(a, b, planner.occupancy(), scratch);
      direct_full_us.push_back(ms(t0) * 1e3);
      t0 = Clock::now();
      planner.checker().checkEdge(a, b, empty, scratch);
      direct_self_us.push_back(ms(t0) * 1e3);
      const int segments = std::clamp(
          static_cast<int>(std::ceil(bound.maxMotion(b - a) / config->roadmap.swept.self_collision_motion_m)), 1,
          1 << 16);
      t0 = Clock::now();
      const bool skipping = (*arm)->edgeSelfCollisionFreeSkipping(a, b, segments, bound, scratch);
      direct_self_skipping_us.push_back(ms(t0) * 1e3);
      self_verdict_mismatches += skipping != (*arm)->edgeSelfCollisionFree(a, b, segments, bound, scratch);
    }
  }

  // Peers on the same checker, on the first peer_queries moves.
  std::vector<std::pair<JointVector, JointVector>> peer_moves(
      moves.begin(), moves.begin() + std::min<long>(peer_queries, static_cast<long>(moves.size())));
  std::vector<double> ours_subset(total.begin(), total.begin() + static_cast<long>(peer_moves.size()));
  Json peers = Json::object();
  const char* names[] = {"RRTConnect", "PRM", "LazyPRM"};
  for (int i = 0; i < 3; ++i) {
    std::cerr << "peer " << names[i] << " on " << peer_moves.size() << " moves\n";
    const PeerResult pr = runPeer(names[i], **arm, planner, robot.sampling, peer_moves, peer_time_s, obstacles,
                                  config->tool_point_in_flange_m);
    const Stats ts = stats(pr.total_ms), tools = stats(pr.tool_m);
    // Travel compared on the moves both solved.
    std::vector<double> both_ours, both_peer;
    for (size_t q = 0; q < pr.tool_per_query.size(); ++q) {
      if (std::isnan(pr.tool_per_query[q]) || std::isnan(tool_per_query[q])) continue;
      both_ours.push_back(tool_per_query[q]);
      both_peer.push_back(pr.tool_per_query[q]);
    }
    const double ours_both = stats(both_ours).mean, peer_both = stats(both_peer).mean;
    peers[names[i]] = {
        {"queries", pr.queries},
        {"total_ms", json(ts)},
        {"success_rate", pr.queries ? static_cast<double>(pr.successes) / pr.queries : 0.0},
        {"tool_mean_m", tools.mean},
        {"validator_collisions", pr.collisions},
        {"median_ratio_to_ours", stats(ours_subset).median > 0 ? ts.median / stats(ours_subset).median : 0.0},
        {"tool_mean_both_solved_m", peer_both},
        {"ours_tool_mean_both_solved_m", ours_both},
        {"tool_ratio_to_ours", ours_both > 0 ? peer_both / ours_both : 0.0},
        {"ours_median_ms_same_moves", stats(ours_subset).median}};
  }

  Json out;
  out["mode"] = quick ? "quick" : "full";
  out["roadmap_entries"] = planner.roadmap().numEntries();
  out["roadmap"] = {{"nodes", num_nodes},      {"edges", num_edges},       {"neighbours", build.neighbours},
                    {"build_s", build_s},      {"file_bytes", file_bytes}, {"load_s", load_s},
                    {"threads", build.threads}};
  out["peak_rss_bytes"] = peakRssBytes();
  out["occupancy"] = {{"block_5000_cells_ms", block_ms},
                      {"block_5000_cells_first_ms", block_first_ms},
                      {"block_5000_cells_min_ms", *std::min_element(block_times.begin(), block_times.end())},
                      {"unblock_5000_cells_ms", unblock_ms},
                      {"edges_blocked_by_5000_random_cells", blocked_by_5000},
                      {"scene_points", scene.size()},
                      {"scene_insert_ms", scene_ms},
                      {"scene_occupied_cells", planner.occupancy().numOccupied()},
                      {"scene_blocked_edges", planner.numBlockedEdges()},
                      {"rebuild_after_queries_ms", rebuild_ms},
                      {"cached_segments_before_rebuild", cached_segments},
                      {"cached_segments_after_rebuild", cached_after_rebuild}};
  out["planning"] = {{"queries", moves.size()},
                     {"success_rate", static_cast<double>(successes) / static_cast<double>(moves.size())},
                     {"direct_paths", direct},
                     {"failures", failures},
                     {"total_ms", json(total_s)},
                     {"total_cpu_ms", json(stats(total_cpu))},
                     {"connect_ms", json(stats(connect))},
                     {"search_ms", json(stats(search))},
                     {"smoothing_ms", json(stats(smoothing))},
                     {"edge_checks", json(stats(checks))},
                     {"cached_checks", json(stats(cached_checks))}};
  out["direct_test_us"] = {{"full", json(stats(direct_full_us))},
                           {"self_collision_only", json(stats(direct_self_us))},
                           {"self_collision_only_skipping", json(stats(direct_self_skipping_us))},
                           {"self_verdict_mismatches", self_verdict_mismatches}};
  out["travel_m"] = {{"tool_mean", tool_s.mean}, {"elbow_mean", elbow_s.mean}, {"tool_median", tool_s.median}};
  out["motion_s"] = json(stats(motion));
  out["waypoints"] = json(stats(waypoints));
  out["validator_collisions"] = collisions;
  if (variants) out["variants"] = variant_json;
  if (compare) out["compare"] = compare_json;
  out["peers"] = peers;
  out["peer_queries"] = peer_moves.size();
  out["peer_time_limit_s"] = peer_time_s;
  const std::string text = jsonText(out) + "\n";
  std::cout << text;
  if (!json_file.empty()) std::ofstream(json_file) << text;
  return collisions == 0 && self_verdict_mismatches == 0 ? 0 : 3;
}
