// PlantScanner over fake hardware and a fake planner: the passes and their heights, retries and merged coverage,
// skipped passes, the fallback to sweeps along y, an unavailable planner, and the unobserved lattice at fusion.
#include "leaf_probe/probing/plant_scanning.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "job_fakes.h"
#include "leaf_probe/planning/motion_time.h"

namespace leaf_probe {
namespace {

using job_fakes::FakeArm;
using job_fakes::FakeChamberHardware;
using job_fakes::FakePlanner;

struct Rig {
  ProbeJobConfig config;
  FakeArm arm;
  FakePlanner planner;
  FakeChamberHardware hardware;
  std::vector<std::string> said;
  std::vector<LeafToReach> to_reach;  ///< what the leaves_to_reach hook answers
  std::string to_reach_error;         ///< ... or this error, when set
  JobEvents events{[this] {
    ProbeJobHooks h;
    h.progress = [this](const std::string& s) { said.push_back(s); };
    h.leaves_to_reach = [this](const PlantBox&) -> Result<std::vector<LeafToReach>> {
      if (!to_reach_error.empty()) return Error{to_reach_error};
      return to_reach;
    };
    return h;
  }()};
  ArmMotion motion{config, arm, Eigen::Vector3d(0.0, 0.0, 0.06), planner, hardware, events};
  PlantScanner scanner{config, Isometry::Identity(), motion, events};
  Rig() { motion.setHome(hardware.joints()); }
  bool saidSomething(const std::string& part) const {
    return std::any_of(said.begin(), said.end(),
                       [&](const std::string& s) { return s.find(part) != std::string::npos; });
  }
  bool warned(const std::string& part) const {
    const auto& w = events.warnings();
    return std::any_of(w.begin(), w.end(), [&](const std::string& s) { return s.find(part) != std::string::npos; });
  }
};

/// 0.30 x 0.25 m, 0.25 m tall, in front of the fake arm's home: two passes along x (0.14 m lines).
PlantBox testPlant() {
  PlantBox box;
  box.id = 1;
  box.min_m = Eigen::Vector3d(0.55, 0.05, 0.0);
  box.max_m = Eigen::Vector3d(0.85, 0.30, 0.25);
  box.centroid_m = 0.5 * (box.min_m + box.max_m);
  return box;
}

constexpr double kPassLengthM = 0.30 + 2 * 0.03;  // box length + both margins

TEST(PlantScanner, PassesCoverTheBoxAtTheCanopyUnderEachStrip) {
  Rig rig;
  // Under pass 1 (y 0.0425..0.1825) the canopy is at 0.20 m, under pass 2 (y 0.1675..0.3075) at 0.28 m.
  rig.motion.setObstacles({{0.70, 0.10, 0.20}, {0.70, 0.24, 0.28}});
  const std::vector<SweepPass> passes = rig.scanner.sweepPasses(testPlant(), 0);
  ASSERT_EQ(passes.size(), 2u);
  EXPECT_NEAR(passes[0].T_base_scanner.translation().y(), 0.1125, 1e-12);
  EXPECT_NEAR(passes[1].T_base_scanner.translation().y(), 0.2375, 1e-12);
  EXPECT_NEAR(passes[0].T_base_scanner.translation().x(), 0.52, 1e-12);
  EXPECT_NEAR(passes[0].canopy_top_m, 0.20, 1e-12);
  EXPECT_NEAR(passes[1].canopy_top_m, 0.28, 1e-12);
  EXPECT_NEAR(passes[0].T_base_scanner.translation().z(), 0.45, 1e-12);
  EXPECT_NEAR(passes[1].T_base_scanner.translation().z(), 0.53, 1e-12);
  for (const SweepPass& p : passes) {
    EXPECT_NEAR(p.motion.length_m, kPassLengthM, 1e-12);
    EXPECT_EQ(p.motion.direction_base, Eigen::Vector3d::UnitX());
    // The scanner looks down, its line across the sweep.
    EXPECT_NEAR((p.T_base_scanner.linear().col(2) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
    EXPECT_NEAR((p.T_base_scanner.linear().col(0) - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
  }
  // Raised by 0.03 m; along y the 0.30 m side needs 3 passes; no map points under a strip: the box top.
  EXPECT_NEAR(rig.scanner.sweepPasses(testPlant(), 0, 0.03)[1].T_base_scanner.translation().z(), 0.56, 1e-12);
  rig.motion.setObstacles({});
  const std::vector<SweepPass> along_y = rig.scanner.sweepPasses(testPlant(), 1);
  ASSERT_EQ(along_y.size(), 3u);
  EXPECT_NEAR(along_y[2].T_base_scanner.translation().z(), 0.25 + 0.25, 1e-12);
  EXPECT_NEAR(along_y[0].motion.length_m, 0.25 + 2 * 0.03, 1e-12);
}

TEST(PlantScanner, CanopyTopIsAQuantileOfThePointsUnderTheStrip) {
  Rig rig;
  rig.config.plants.box_quantile = 0.9;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i <= 100; ++i) points.emplace_back(0.7, 0.1, 0.01 * i);
  points.emplace_back(0.9, 0.1, 5.0);  // outside the strip: ignored
  rig.motion.setObstacles(points);
  EXPECT_NEAR(rig.scanner.canopyTopUnder({0.6, 0.0}, {0.8, 0.2}, -1.0), 0.90, 1e-12);
  EXPECT_EQ(rig.scanner.canopyTopUnder({0.0, 0.5}, {0.1, 0.6}, -1.0), -1.0);
}

TEST(PlantScanner, CompleteSweepsAreTakenOnce) {
  Rig rig;
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  ASSERT_EQ(rig.hardware.sweeps.size(), 2u);
  EXPECT_EQ(plant.scan_lines, 2u * 361u);
  EXPECT_EQ(plant.scan_points, scan.size());
  EXPECT_GT(scan.size(), 0u);
  ASSERT_EQ(plant.coverage.strips.size(), 2u);
  EXPECT_NEAR(plant.unobserved_m, 0.0, 1e-12);
  EXPECT_TRUE(rig.events.warnings().empty());
  // Each sweep starts where the arm was moved, at the pass's start. The hardware is asked for what the line sees
  // beside the plant's crop (box and margins) too, 0.15 m on each side and above: a neighbour's leaf there is kept
  // as an obstacle (ASeenLeafBeyondTheCropIsAnObstacleNotPartOfTheScan).
  for (size_t i = 0; i < 2; ++i) {
    const FakeChamberHardware::Sweep& s = rig.hardware.sweeps[i];
    ASSERT_TRUE(s.motion.q_start.has_value());
    EXPECT_NEAR(
        (rig.motion.kinematics().forward(*s.motion.q_start).translation() - s.motion.T_base_flange_start.translation())
            .norm(),
        0.0, 1e-9);
    EXPECT_NEAR(s.motion.T_base_flange_start.translation().x(), 0.52, 1e-6);
    EXPECT_NEAR(s.motion.T_base_flange_start.translation().z(), 0.50, 1e-6);
    EXPECT_NEAR(s.crop.min_m.x(), 0.52 - 0.15, 1e-12);
    EXPECT_NEAR(s.crop.max_m.y(), 0.33 + 0.15, 1e-12);
    EXPECT_NEAR(s.crop.min_m.z(), -1.0, 1e-12);
    EXPECT_NEAR(s.crop.max_m.z(), 0.28 + 1.0, 1e-12);
  }
  // Every path executed plus both sweeps count as robot motion.
  double expected_s = 2.0 * trapezoidTime(kPassLengthM, 0.1, 0.5);
  for (const auto& path : rig.hardware.paths) expected_s += pathTime(path, rig.config.motion);
  EXPECT_NEAR(rig.motion.robotMotionS(), expected_s, 1e-9);
}

// Scans the test plant with every line `line_period_s` apart in time; false when the scan failed.
bool scanWithLinePeriod(Rig& rig, double line_period_s) {
  rig.hardware.scripted_sweep = [&rig, line_period_s](const SweepMotion& motion, size_t) {
    SweepScan scan = rig.hardware.fullSweep(motion);
    scan.line_period_s = line_period_s;
    return scan;
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  const bool ok = static_cast<bool>(rig.scanner.scanPlant(plant, scan));
  EXPECT_EQ(plant.scan_lines, rig.hardware.sweeps.size() * 361u) << "every sweep's lines are kept";
  return ok;
}

// A driver that delivers 100 lines a second puts lines 1 mm apart at 0.1 m/s: the first pass is swept again at
// 0.05 m/s (0.5 mm), the second pass at that speed from the start, and both sweeps' lines of the first pass are kept.
TEST(PlantScanner, SparseLinesSlowTheSweepsDown) {
  Rig rig;
  ASSERT_TRUE(scanWithLinePeriod(rig, 0.01));
  ASSERT_EQ(rig.hardware.sweeps.size(), 3u);
  EXPECT_NEAR(rig.hardware.sweeps[0].motion.speed_mps, 0.1, 1e-12);
  EXPECT_NEAR(rig.hardware.sweeps[1].motion.speed_mps, 0.05, 1e-12);
  EXPECT_NEAR(rig.hardware.sweeps[2].motion.speed_mps, 0.05, 1e-12);
  EXPECT_NEAR((rig.hardware.sweeps[1].motion.T_base_flange_start.translation() -
               rig.hardware.sweeps[0].motion.T_base_flange_start.translation())
                  .norm(),
              0.0, 1e-9)
      << "the sparse pass is swept again from its own start";
  EXPECT_TRUE(rig.saidSomething("sweeping at 0.050 m/s from now on"));
  EXPECT_TRUE(rig.events.warnings().empty());

  // Lines at the limit (5 ms at 0.1 m/s: 0.5 mm) are dense enough.
  Rig at_limit;
  ASSERT_TRUE(scanWithLinePeriod(at_limit, 0.005));
  EXPECT_EQ(at_limit.hardware.sweeps.size(), 2u);
}

TEST(PlantScanner, AShortSweepIsTakenAgainAndTheLinesAreMerged) {
  Rig rig;
  // The first sweep loses 0.10 m of lines; the second is complete.
  rig.hardware.scripted_sweep = [&](const SweepMotion& m, size_t index) {
    return index == 0 ? rig.hardware.sweepWithGap(m, 0.10, 0.20) : rig.hardware.fullSweep(m);
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  ASSERT_EQ(rig.hardware.sweeps.size(), 3u);  // pass 1 twice, pass 2 once
  EXPECT_NEAR(rig.hardware.sweeps[1].motion.T_base_flange_start.translation().y(), 0.1125, 1e-6);
  EXPECT_NEAR(plant.unobserved_m, 0.0, 1e-12);
  EXPECT_TRUE(rig.events.warnings().empty());
  EXPECT_TRUE(rig.saidSomething("pass 1: complete on sweep 2"));
  // Both sweeps' lines are kept: pass 1 at 0..100 and 200..360 mm, then 0..360 mm; pass 2 at 0..360 mm (1 mm apart).
  EXPECT_EQ(plant.scan_lines, (101u + 161u) + 361u + 361u);
}

TEST(PlantScanner, ALastingGapIsReportedAndBlockedAtFusion) {
  Rig rig;
  // Pass 1 loses the same 0.10 m in every sweep.
  rig.hardware.scripted_sweep = [&](const SweepMotion& m, size_t) {
    const bool pass1 = std::abs(m.T_base_flange_start.translation().y() - 0.1125) < 1e-3;
    return pass1 ? rig.hardware.sweepWithGap(m, 0.10, 0.20) : rig.hardware.fullSweep(m);
  };
  ProbeJobSummary summary;
  std::vector<pcl::PointCloud<pcl::PointXYZ>> scans;
  ASSERT_TRUE(rig.scanner.scanPlants(summary, {testPlant()}, scans));
  ASSERT_EQ(summary.plants.size(), 1u);
  const PlantResult& plant = summary.plants[0];
  EXPECT_EQ(rig.hardware.sweeps.size(), 1u + 2u + 1u);  // pass 1 with both retries, pass 2
  // The gap less the 1 mm each placed line stands for on either side.
  EXPECT_NEAR(plant.unobserved_m, 0.098, 1e-6);
  ASSERT_EQ(rig.events.warnings().size(), 1u);
  EXPECT_NE(rig.events.warnings()[0].find("pass 1: still 98 mm of 360 mm unobserved"), std::string::npos)
      << rig.events.warnings()[0];
  EXPECT_NE(rig.events.warnings()[0].find("after 3 sweep(s)"), std::string::npos);

  // Fusion: the gap becomes a lattice of obstacle points under pass 1 between x 0.621 and 0.719, and the planner
  // and the validity test get them.
  const std::vector<Eigen::Vector3d> map_points = {{0.70, 0.10, 0.20}, {0.70, 0.24, 0.20}};
  rig.scanner.fuse(summary, map_points, scans);
  const PlantResult& fused = summary.plants[0];
  ASSERT_GT(fused.unobserved_points, 0u);
  EXPECT_EQ(summary.fused_points, rig.motion.obstacles().size());
  EXPECT_EQ(rig.planner.obstacle_sets.back(), rig.motion.obstacles().size());
  EXPECT_TRUE(rig.warned("mm of its passes were not observed"));
  const std::vector<Eigen::Vector3d>& obstacles = rig.motion.obstacles();
  size_t in_gap = 0;
  const size_t unobserved_end = obstacles.size() - fused.shadow_points;  // the shadow's points come last
  for (size_t i = unobserved_end - fused.unobserved_points; i < unobserved_end; ++i) {
    const Eigen::Vector3d& p = obstacles[i];
    EXPECT_GT(p.x(), 0.621 - 0.008);
    EXPECT_LT(p.x(), 0.719 + 0.008);
    EXPECT_LT(p.y(), 0.1825 + 0.03 + 0.008);  // the strip and the crop margin beside it
    if (p.x() > 0.63 && p.x() < 0.71) ++in_gap;
  }
  EXPECT_GT(in_gap, 0u);
}

TEST(PlantScanner, ASeenLeafBeyondTheCropIsAnObstacleNotPartOfTheScan) {
  Rig rig;
  // Every sweep also sees a neighbour's leaf tip 2 cm beyond the crop's side (y 0.33) and one 5 cm above its top.
  const Eigen::Vector3f beside(0.70f, 0.35f, 0.20f), above(0.70f, 0.20f, 0.33f);
  rig.hardware.scripted_sweep = [&](const SweepMotion& m, size_t) {
    SweepScan s = rig.hardware.fullSweep(m);
    s.points.push_back(beside);
    s.points.push_back(above);
    return s;
  };
  ProbeJobSummary summary;
  std::vector<pcl::PointCloud<pcl::PointXYZ>> scans;
  ASSERT_TRUE(rig.scanner.scanPlants(summary, {testPlant()}, scans));
  ASSERT_EQ(scans.size(), 1u);
  auto near = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return (a - b).norm() < 1e-4f; };
  for (const auto& p : scans[0]) {
    ASSERT_FALSE(near(p.getVector3fMap(), beside));  // not the plant's: segmentation never sees it
    ASSERT_FALSE(near(p.getVector3fMap(), above));
  }
  // The Kinect missed the tip; a map point 1 cm from it, observed by pass 2 and explained by the tip, is replaced.
  const std::vector<Eigen::Vector3d> map_points = {{0.70, 0.34, 0.20}};
  rig.scanner.fuse(summary, map_points, scans);
  size_t beside_found = 0, above_found = 0;
  for (const Eigen::Vector3d& p : rig.motion.obstacles()) {
    beside_found += near(p.cast<float>(), beside) ? 1 : 0;
    above_found += near(p.cast<float>(), above) ? 1 : 0;
  }
  EXPECT_GE(beside_found, 1u);
  EXPECT_GE(above_found, 1u);
}

TEST(PlantScanner, APassThatCannotBeSweptIsSkippedAndReported) {
  Rig rig;
  // No path to any start over pass 2 (y > 0.2), at any height.
  rig.planner.answer = [&](const JointVector& a, const JointVector& b) {
    if (rig.motion.kinematics().forward(b).translation().y() > 0.2) {
      PlanResult r;
      r.status = PlanStatus::kNoPath;
      r.message = "blocked";
      return r;
    }
    return FakePlanner::straight(a, b);
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  ASSERT_EQ(rig.hardware.sweeps.size(), 1u);
  ASSERT_EQ(rig.events.warnings().size(), 1u);
  EXPECT_NE(rig.events.warnings()[0].find("scan: plant 1: skipped pass 2/2 along x with the scanner 0.25..0.37 m"),
            std::string::npos)
      << rig.events.warnings()[0];
  // The skipped strip is kept, unobserved over its whole length.
  ASSERT_EQ(plant.coverage.strips.size(), 2u);
  EXPECT_NEAR(plant.unobserved_m, kPassLengthM, 1e-9);
}

TEST(PlantScanner, NoPassAlongXFallsBackToY) {
  Rig rig;
  // Starts with the scanner line along base y (the x passes) are refused.
  rig.planner.answer = [&](const JointVector& a, const JointVector& b) {
    if (std::abs(rig.motion.kinematics().forward(b).linear().col(0).y()) > 0.9) {
      PlanResult r;
      r.status = PlanStatus::kNoPath;
      r.message = "blocked";
      return r;
    }
    return FakePlanner::straight(a, b);
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  ASSERT_EQ(rig.hardware.sweeps.size(), 3u);
  for (const auto& s : rig.hardware.sweeps) EXPECT_EQ(s.motion.direction_base, Eigen::Vector3d::UnitY());
  EXPECT_TRUE(rig.saidSomething("no pass along x can be swept; trying y"));
  EXPECT_TRUE(rig.events.warnings().empty());
  // The three passes along y observed their strips completely.
  ASSERT_GE(plant.coverage.strips.size(), 3u);
  for (size_t i = plant.coverage.strips.size() - 3; i < plant.coverage.strips.size(); ++i) {
    EXPECT_EQ(plant.coverage.strips[i].direction, Eigen::Vector3d::UnitY());
    EXPECT_NEAR(plant.coverage.strips[i].uncoveredLength(rig.config.coverage.min_gap_m), 0.0, 1e-12);
  }
}

TEST(PlantScanner, NoSweepAtAllFailsThePlant) {
  Rig rig;
  rig.planner.answer = [](const JointVector&, const JointVector&) {
    PlanResult r;
    r.status = PlanStatus::kNoPath;
    r.message = "blocked";
    return r;
  };
  ProbeJobSummary summary;
  std::vector<pcl::PointCloud<pcl::PointXYZ>> scans;
  const Status status = rig.scanner.scanPlants(summary, {testPlant()}, scans);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().rfind("plant 1: no collision-free sweep: pass 1/2", 0), 0u) << status.error();
  EXPECT_TRUE(rig.hardware.sweeps.empty());
  EXPECT_TRUE(summary.plants.empty());
}

TEST(PlantScanner, AnUnavailablePlannerStopsAtOnce) {
  Rig rig;
  rig.planner.unavailable = true;
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  const Status status = rig.scanner.scanPlant(plant, scan);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().find("planner unavailable"), std::string::npos) << status.error();
  EXPECT_EQ(rig.planner.queries.size(), 1u);
  EXPECT_TRUE(rig.hardware.sweeps.empty());
}

TEST(PlantScanner, SweepFromSetsTheStartAndSweeps) {
  Rig rig;
  Isometry T_base_scanner = Isometry::Identity();
  T_base_scanner.linear().col(0) = Eigen::Vector3d::UnitY();
  T_base_scanner.linear().col(2) = -Eigen::Vector3d::UnitZ();
  T_base_scanner.linear().col(1) = Eigen::Vector3d::UnitX();
  T_base_scanner.translation() = Eigen::Vector3d(0.55, 0.15, 0.45);
  SweepMotion motion;
  motion.length_m = 0.2;
  auto swept = rig.scanner.sweepFrom(T_base_scanner, motion, CropBox{});
  ASSERT_TRUE(swept) << swept.error();
  EXPECT_EQ(swept->lines, 201u);
  ASSERT_EQ(rig.hardware.sweeps.size(), 1u);
  EXPECT_NEAR((rig.hardware.sweeps[0].motion.T_base_flange_start.translation() - T_base_scanner.translation()).norm(),
              0.0, 1e-9);
}

/// The map the Kinect gave: a canopy sheet at z 0.25 over the far half of the box, and a leaf at z 0.0 under the
/// near half, 0.50 m below the top passes (beyond the line's 0.445 m): the top passes cannot see it.
std::vector<Eigen::Vector3d> mapWithADeepLeaf() {
  std::vector<Eigen::Vector3d> map;
  for (double x = 0.70; x <= 0.85; x += 0.005)
    for (double y = 0.05; y <= 0.30; y += 0.005) map.emplace_back(x, y, 0.25);
  for (double x = 0.58; x <= 0.66; x += 0.005)
    for (double y = 0.08; y <= 0.16; y += 0.005) map.emplace_back(x, y, 0.0);
  return map;
}

/// The deep leaf of mapWithADeepLeaf(), 8 x 8 cm at z = 0, in the lines of a sweep lowered under 0.45 m: the
/// top passes (0.50 m) do not reach it.
void addDeepLeafIfLowered(Rig& rig, const SweepMotion& m, SweepScan& scan) {
  if (rig.hardware.scannerAt(m, 0.0).z() >= 0.45) return;
  for (double x = 0.58; x <= 0.66; x += 0.002)
    for (double y = 0.08; y <= 0.16; y += 0.002) scan.points.emplace_back(x, y, 0.0);
}

TEST(PlantScanner, ExtraViewsSweepWhereTheMapHoldsWhatTheScanDidNot) {
  Rig rig;
  rig.config.extra_views_budget_s = 20.0;
  rig.config.coverage.shadow_depth_m = 0.0;  // the map's targets alone (unknown space: the next test)
  rig.motion.setObstacles(mapWithADeepLeaf());
  // Every sweep sees the canopy sheet where it is; a lowered line also reaches the deep leaf.
  rig.hardware.scripted_sweep = [&](const SweepMotion& m, size_t) {
    SweepScan scan = rig.hardware.fullSweep(m);
    scan.points.erase(
        std::remove_if(scan.points.begin(), scan.points.end(), [](const Eigen::Vector3f& p) { return p.x() < 0.70f; }),
        scan.points.end());
    addDeepLeafIfLowered(rig, m, scan);
    return scan;
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  const ExtraViewsResult& x = plant.extra_views;
  for (const std::string& line : rig.said) {
    if (line.find("extra views") != std::string::npos) std::printf("%s\n", line.c_str());
  }
  EXPECT_EQ(x.candidates, 6u);  // two passes, each tilted both ways and lowered
  ASSERT_GE(x.swept, 1u);
  ASSERT_EQ(x.sweeps.size(), x.swept);
  EXPECT_NE(x.sweeps[0].find("lowered"), std::string::npos) << x.sweeps[0];
  EXPECT_EQ(rig.hardware.sweeps.size(), 2u + x.swept);
  EXPECT_GT(x.unseen_before_m2, 0.005);  // the deep leaf, about 0.8 x 0.8 dm
  EXPECT_LT(x.unseen_after_m2, 0.2 * x.unseen_before_m2);
  EXPECT_GT(x.points, 0u);
  EXPECT_LE(x.motion_s, rig.config.extra_views_budget_s + 1e-9);
  EXPECT_NE(rig.scanner.topPassScan(plant.box.id), nullptr);
  // The deep leaf is in the plant's scan now.
  const bool deep = std::any_of(scan.begin(), scan.end(), [](const pcl::PointXYZ& p) { return std::abs(p.z) < 0.001; });
  EXPECT_TRUE(deep);
  EXPECT_TRUE(rig.events.warnings().empty());
}

/// A map of the canopy sheet the rig's sweeps see (z 0.25 over the plant box).
std::vector<Eigen::Vector3d> canopySheet() {
  std::vector<Eigen::Vector3d> canopy;
  for (double x = 0.55; x <= 0.85; x += 0.005)
    for (double y = 0.05; y <= 0.30; y += 0.005) canopy.emplace_back(x, y, 0.25);
  return canopy;
}

/// testPlant() scanned by the rig over `map`.
PlantResult scanOver(Rig& rig, const std::vector<Eigen::Vector3d>& map) {
  rig.motion.setObstacles(map);
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  EXPECT_TRUE(rig.scanner.scanPlant(plant, scan));
  return plant;
}

TEST(PlantScanner, NoExtraViewWithoutBudgetOrWithNothingUnseen) {
  {
    Rig rig;
    rig.config.extra_views_budget_s = 0.0;  // the paper's scan, the default
    const PlantResult plant = scanOver(rig, mapWithADeepLeaf());
    EXPECT_EQ(rig.hardware.sweeps.size(), 2u);
    EXPECT_EQ(plant.extra_views.candidates, 0u);
    EXPECT_EQ(rig.scanner.topPassScan(plant.box.id), nullptr);
  }
  {
    Rig rig;  // the map holds only what the top passes see, and unseen space under it is not asked about
    rig.config.extra_views_budget_s = 20.0;
    rig.config.coverage.shadow_depth_m = 0.0;
    const PlantResult plant = scanOver(rig, canopySheet());
    EXPECT_EQ(rig.hardware.sweeps.size(), 2u);
    EXPECT_EQ(plant.extra_views.swept, 0u);
    EXPECT_LT(plant.extra_views.unseen_before_m2, rig.config.extra_view_min_area_m2);
  }
}

TEST(PlantScanner, ExtraViewsLookIntoTheSpaceNoSensorSawUnderTheCanopy) {
  // The same map, shadows on (the default) and no Kinect space: under the sheet the lines saw is space neither
  // sensor saw, where leaves neither map holds may be. The extra views look there, tilted under its edges first,
  // within the budget.
  Rig rig;
  rig.config.extra_views_budget_s = 20.0;
  const PlantResult plant = scanOver(rig, canopySheet());
  const ExtraViewsResult& x = plant.extra_views;
  EXPECT_LT(x.unseen_before_m2, rig.config.extra_view_min_area_m2);  // nothing of the map is unseen
  ASSERT_GE(x.swept, 1u);
  EXPECT_EQ(rig.hardware.sweeps.size(), 2u + x.swept);
  // First the views under the sheet's edges, each predicted to reach hundreds of cm^2 of it (the sheet is 750 cm^2).
  ASSERT_GE(x.sweeps.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_NE(x.sweeps[i].find("tilted"), std::string::npos) << x.sweeps[i];
    EXPECT_GT(std::stod(x.sweeps[i].substr(x.sweeps[i].find("predicted ") + 10)), 100.0) << x.sweeps[i];
  }
  EXPECT_LE(x.motion_s, rig.config.extra_views_budget_s + 1e-9);
}

// A revisit day: leaf 7 lay 0.0 m high under pass 1, 0.5 m under its scanner, beyond the line's 0.445 m; leaf 9 at
// 0.15 m under pass 2, within it. Pass 1 alone is swept again, 0.08 m lower, and the deep leaf is in the scan.
TEST(PlantScanner, ALeafToReachBeyondItsPassesRangeGetsThePassLowered) {
  Rig rig;
  rig.to_reach = {{7, Eigen::Vector3d(0.62, 0.12, 0.0)}, {9, Eigen::Vector3d(0.75, 0.24, 0.15)}};
  rig.motion.setObstacles(mapWithADeepLeaf());
  rig.hardware.scripted_sweep = [&](const SweepMotion& m, size_t) {
    SweepScan scan = rig.hardware.fullSweep(m);
    addDeepLeafIfLowered(rig, m, scan);
    return scan;
  };
  PlantResult plant;
  plant.box = testPlant();
  pcl::PointCloud<pcl::PointXYZ> scan;
  ASSERT_TRUE(rig.scanner.scanPlant(plant, scan));
  const ReachSweepsResult& r = plant.reach_sweeps;
  EXPECT_EQ(r.leaves, 2u);
  EXPECT_EQ(r.too_deep, 1u);
  ASSERT_EQ(r.swept, 1u);
  ASSERT_EQ(r.sweeps.size(), 1u);
  EXPECT_NE(r.sweeps[0].find("lowered 0.08 m over pass 1 for leaf 7"), std::string::npos) << r.sweeps[0];
  ASSERT_EQ(rig.hardware.sweeps.size(), 3u);
  const Eigen::Vector3d top = rig.hardware.scannerAt(rig.hardware.sweeps[0].motion, 0.0);
  const Eigen::Vector3d lowered = rig.hardware.scannerAt(rig.hardware.sweeps[2].motion, 0.0);
  EXPECT_NEAR(top.z() - lowered.z(), rig.config.extra_view_lowering_m, 1e-6);
  EXPECT_NEAR(top.y(), lowered.y(), 1e-6) << "the same strip";
  EXPECT_GT(r.points, 0u);
  EXPECT_GT(r.motion_s, 0.0);
  const bool deep = std::any_of(scan.begin(), scan.end(), [](const pcl::PointXYZ& p) { return std::abs(p.z) < 0.001; });
  EXPECT_TRUE(deep);
  EXPECT_TRUE(rig.events.warnings().empty());
}

// A leaf 0.025 m beyond the reach (0.05 m high: 0.45 m under the scanner, the margin included) gets its pass only as
// much lower as it needs, 0.03 m, not the full extra_view_lowering_m.
TEST(PlantScanner, APassIsLoweredOnlyAsFarAsTheLeafNeeds) {
  Rig rig;
  rig.to_reach = {{4, Eigen::Vector3d(0.62, 0.12, 0.05)}};
  const PlantResult plant = scanOver(rig, mapWithADeepLeaf());
  ASSERT_EQ(plant.reach_sweeps.swept, 1u);
  ASSERT_EQ(rig.hardware.sweeps.size(), 3u);
  const Eigen::Vector3d top = rig.hardware.scannerAt(rig.hardware.sweeps[0].motion, 0.0);
  const Eigen::Vector3d lowered = rig.hardware.scannerAt(rig.hardware.sweeps[2].motion, 0.0);
  EXPECT_NEAR(top.z() - lowered.z(), 0.03, 1e-6);
  EXPECT_NE(plant.reach_sweeps.sweeps[0].find("lowered 0.03 m over pass 1 for leaf 4"), std::string::npos);
}

TEST(PlantScanner, ReachingRevisitedLeavesCanBeSwitchedOff) {
  Rig rig;
  rig.config.reach_revisited_leaves = false;
  rig.to_reach = {{7, Eigen::Vector3d(0.62, 0.12, 0.0)}};
  const PlantResult plant = scanOver(rig, mapWithADeepLeaf());
  EXPECT_EQ(rig.hardware.sweeps.size(), 2u);
  EXPECT_EQ(plant.reach_sweeps.swept, 0u);
}

TEST(PlantScanner, LeavesWithinRangeOrNoneAddNoSweep) {
  for (const std::vector<LeafToReach>& leaves :
       {std::vector<LeafToReach>{}, std::vector<LeafToReach>{{3, Eigen::Vector3d(0.62, 0.12, 0.10)}}}) {
    Rig rig;
    rig.to_reach = leaves;
    const PlantResult plant = scanOver(rig, mapWithADeepLeaf());
    EXPECT_EQ(rig.hardware.sweeps.size(), 2u);
    EXPECT_EQ(plant.reach_sweeps.leaves, leaves.size());
    EXPECT_EQ(plant.reach_sweeps.too_deep, 0u);
    EXPECT_EQ(plant.reach_sweeps.swept, 0u);
  }
}

TEST(PlantScanner, AStudyThatCannotSayTheLeavesIsWarnedAndThePlantScannedAsUsual) {
  Rig rig;
  rig.to_reach_error = "database is locked";
  const PlantResult plant = scanOver(rig, mapWithADeepLeaf());
  EXPECT_EQ(rig.hardware.sweeps.size(), 2u);
  EXPECT_EQ(plant.reach_sweeps.swept, 0u);
  EXPECT_TRUE(rig.warned("no lowered sweeps for last time's leaves (database is locked)"));
}

}  // namespace
}  // namespace leaf_probe
