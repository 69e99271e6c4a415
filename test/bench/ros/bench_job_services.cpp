// Scenario benchmark: what the job pays for planning and leaf segmentation over ROS (RosMotionPlanner over
// prmce_planner's plan_path, RosLeafSegmentation over leaf_segmenter's segment_leaves) against the same core in this
// process (InProcessMotionPlanner on the same roadmap file and obstacle points, InProcessLeafSegmentation with the
// same perception.yaml). Each query runs both ways back to back (alternating which goes first), so the per-call
// difference is the transport: serialization, loopback TCP, conversions. Writes JSON (~output) with medians and p95.
// Run: roslaunch leaf_probe bench_job_services.launch (test/bench/ros/), see docs/planner.md.
#include <ros/package.h>
#include <ros/ros.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <random>
#include <sstream>

#include "../../support/synthetic_plant.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/ros/ros_job_services.h"

namespace {

using Clock = std::chrono::steady_clock;
using namespace leaf_probe;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

leaf_probe::Json stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return {{"n", 0}};
  const auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))]; };
  return {{"n", v.size()}, {"median_ms", at(0.5)}, {"p95_ms", at(0.95)}, {"min_ms", v.front()}, {"max_ms", v.back()}};
}

leaf_probe::Json block(const std::vector<double>& local, const std::vector<double>& ros_ms) {
  std::vector<double> diff(local.size());
  for (size_t i = 0; i < local.size(); ++i) diff[i] = ros_ms[i] - local[i];
  return {{"in_process", stats(local)}, {"ros", stats(ros_ms)}, {"transport", stats(diff)}};
}

int run(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  const std::string pkg = ros::package::getPath("leaf_probe");
  const std::string output = pnh.param<std::string>("output", "/tmp/bench_job_services.json");
  const int queries = pnh.param("queries", 300);
  const int segmentations = pnh.param("segmentations", 10);
  const int roadmap_nodes = pnh.param("roadmap_nodes", 1500);

  RobotConfig robot;
  auto arm = CollisionModelArm::fromRobotConfigFile(pkg + "/config/robot.yaml", &robot);
  auto config = loadPlannerConfigFile(pkg + "/config/planner.yaml");
  if (!arm || !config) {
    ROS_FATAL_STREAM("bench: " << (arm ? config.error() : arm.error()));
    return 1;
  }
  RoadmapBuildConfig build = config->roadmap;
  build.sample_lower_rad = robot.sampling.lower;
  build.sample_upper_rad = robot.sampling.upper;
  build.nodes = roadmap_nodes;
  RosJobServicesConfig transport;
  auto remote_planner = RosMotionPlanner::connect(nh, transport);  // after the node has loaded (or built) the file
  auto remote_segmentation = RosLeafSegmentation::connect(nh, transport);
  if (!remote_planner || !remote_segmentation) {
    ROS_FATAL_STREAM("bench: " << (remote_planner ? remote_segmentation.error() : remote_planner.error()));
    return 1;
  }
  auto roadmap =
      loadRoadmap(config->roadmap_file + ".n" + std::to_string(roadmap_nodes), roadmapHash(**arm, build), "");
  if (!roadmap) {
    ROS_FATAL_STREAM("bench: " << roadmap.error());
    return 1;
  }
  const uint64_t hash = roadmap->hash;
  const size_t nodes = roadmap->nodes.size();
  PrmcePlanner planner(**arm, std::move(roadmap).value(), config->online);
  InProcessMotionPlanner local_planner(planner);
  if (auto status = (*remote_planner)->checkRoadmap(hash, nodes); !status) {
    ROS_FATAL_STREAM("bench: " << status.error());
    return 1;
  }

  // Obstacles: the probe's box halfway along a few random motions, sampled every 1 cm (like plant surfaces).
  std::mt19937 rng(7);
  auto random_free = [&] {
    for (;;) {
      JointVector q;
      for (int j = 0; j < kNumJoints; ++j) {
        q[j] = std::uniform_real_distribution<double>(robot.sampling.lower[j], robot.sampling.upper[j])(rng);
      }
      if (!(*arm)->inSelfCollision(q)) return q;
    }
  };
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d c = (*arm)->framesInBase(random_free())[5].translation();
    for (double dx = -0.05; dx <= 0.05; dx += 0.01)
      for (double dy = -0.05; dy <= 0.05; dy += 0.01) points.push_back(c + Eigen::Vector3d(dx, dy, 0.0));
  }
  std::vector<double> add_local, add_ros;
  for (int rep = 0; rep < 5; ++rep) {
    Clock::time_point t0 = Clock::now();
    (void)local_planner.clearOccupancy();
    (void)local_planner.addObstaclePoints(points);
    add_local.push_back(msSince(t0));
    t0 = Clock::now();
    (void)(*remote_planner)->clearOccupancy();
    if (auto added = (*remote_planner)->addObstaclePoints(points); !added) {
      ROS_FATAL_STREAM("bench: " << added.error());
      return 1;
    }
    add_ros.push_back(msSince(t0));
  }

  std::vector<double> plan_local, plan_ros;
  size_t same = 0;
  for (int i = 0; i < queries && ros::ok(); ++i) {
    const JointVector a = random_free(), b = random_free();
    PlanResult l, r;
    double tl = 0.0, tr = 0.0;
    for (int k = 0; k < 2; ++k) {
      const Clock::time_point t0 = Clock::now();
      if ((k == 0) == (i % 2 == 0)) {
        l = local_planner.plan(a, b);
        tl = msSince(t0);
      } else {
        r = (*remote_planner)->plan(a, b);
        tr = msSince(t0);
      }
    }
    same += l.status == r.status && l.path == r.path;
    plan_local.push_back(tl);
    plan_ros.push_back(tr);
  }

  const std::string perception = pkg + "/config/perception.yaml";
  auto yaml = loadYamlFile(perception);
  if (!yaml) {
    ROS_FATAL_STREAM("bench: " << yaml.error());
    return 1;
  }
  auto leaf_config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], perception);
  if (!leaf_config) {
    ROS_FATAL_STREAM("bench: " << leaf_config.error());
    return 1;
  }
  const LeafSegmenter segmenter(*leaf_config);
  InProcessLeafSegmentation local_segmentation(segmenter);
  leaf_probe::test::SyntheticPlantOptions plant_options;
  plant_options.spacing_m = 0.001;  // the job's 1 mm scan voxels
  const auto plant = leaf_probe::test::makeSyntheticPlant(plant_options);
  std::vector<double> seg_local, seg_ros;
  for (int i = 0; i < segmentations && ros::ok(); ++i) {
    double tl = 0.0, tr = 0.0;
    for (int k = 0; k < 2; ++k) {
      const Clock::time_point t0 = Clock::now();
      if ((k == 0) == (i % 2 == 0)) {
        auto s = local_segmentation.segment(plant.cloud, 0);
        tl = msSince(t0);
      } else {
        auto s = (*remote_segmentation)->segment(plant.cloud, 0);
        tr = msSince(t0);
        if (!s) ROS_WARN_STREAM("bench: " << s.error());
      }
    }
    seg_local.push_back(tl);
    seg_ros.push_back(tr);
  }

  const leaf_probe::Json json = {{"roadmap_nodes", nodes},
                                 {"obstacle_points", points.size()},
                                 {"plan_queries", plan_local.size()},
                                 {"plans_identical", same},
                                 {"plant_points", plant.cloud.size()},
                                 {"plan_path", block(plan_local, plan_ros)},
                                 {"add_obstacle_points", block(add_local, add_ros)},
                                 {"segment_leaves", block(seg_local, seg_ros)}};
  const std::string text = leaf_probe::jsonText(json) + "\n";
  std::ofstream(output) << text;
  std::cout << text;
  ROS_INFO_STREAM("bench: wrote " << output);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "bench_job_services");
  ros::NodeHandle nh, pnh("~");
  const int rc = run(nh, pnh);
  ros::shutdown();
  return rc;
}
