#include "leaf_probe/ros/prmce_planner_node.h"

#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/MarkerArray.h>

#include <filesystem>
#include <stdexcept>

#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/ros/service_conversions.h"

namespace leaf_probe {

namespace {
constexpr int kFlangeFrame = 6;
constexpr int kPathSamplesPerSegment = 20;
constexpr double kLineWidthM = 0.003;

visualization_msgs::Marker marker(const std::string& frame, const std::string& ns, int type, float r, float g, float b,
                                  float a) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp = ros::Time::now();
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = kLineWidthM;
  m.color.r = r;
  m.color.g = g;
  m.color.b = b;
  m.color.a = a;
  return m;
}
}  // namespace

PrmcePlannerNode::PrmcePlannerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  pnh.param("frame_id", frame_id_, frame_id_);
  pnh.param("blocked_edges", blocked_edges_, blocked_edges_);
  pnh.param("blocked_edge_width_m", blocked_edge_width_m_, blocked_edge_width_m_);
  const std::string planner_file = configFilePath(pnh, "planner_config", "planner.yaml");
  const std::string robot_file = configFilePath(pnh, "robot_config", "robot.yaml");
  Result<PlannerConfig> config = loadPlannerConfigFile(planner_file);
  if (!config) throw std::runtime_error(config.error());
  config_ = *config;
  pnh.param("roadmap_file", config_.roadmap_file, config_.roadmap_file);
  int roadmap_nodes = 0;
  pnh.param("roadmap_nodes", roadmap_nodes, 0);
  if (roadmap_nodes < 0) throw std::runtime_error("~roadmap_nodes must not be negative");
  if (roadmap_nodes > 0) {  // as prepareJob (probing/job_setup.cpp): the same file for the same size
    config_.roadmap.nodes = roadmap_nodes;
    config_.roadmap_file += ".n" + std::to_string(roadmap_nodes);
  }
  // The job's robot (probing/job_setup.h): the calibrated mounts and tip, so the roadmap is the job's.
  std::string calibration_dir = (std::filesystem::path(robot_file).parent_path() / "calibration").string();
  pnh.param("calibration_dir", calibration_dir, calibration_dir);
  RobotConfig robot;
  auto arm = pipelineArmModel(robot_file, calibration_dir, &robot);
  if (!arm) throw std::runtime_error(arm.error());
  arm_ = std::move(arm).value();
  config_.roadmap.sample_lower_rad = robot.sampling.lower;
  config_.roadmap.sample_upper_rad = robot.sampling.upper;

  bool build_missing = false;
  pnh.param("build_missing_roadmap", build_missing, false);
  const uint64_t hash = roadmapHash(*arm_, config_.roadmap);
  const std::string hint = rebuildCommand(config_.roadmap, config_.roadmap_file);
  const ros::WallTime t0 = ros::WallTime::now();
  Result<Roadmap> roadmap = loadRoadmap(config_.roadmap_file, hash, hint);
  if (!roadmap && build_missing) {
    // Missing, or built for another robot model or other parameters (as the job's prepareJob does): build it once.
    ROS_WARN_STREAM("prmce_planner: " << roadmap.error() << "; building it (N=" << config_.roadmap.nodes
                                      << ", K=" << config_.roadmap.neighbours << ") into " << config_.roadmap_file);
    roadmap = buildRoadmap(*arm_, config_.roadmap);
    if (!roadmap) throw std::runtime_error(roadmap.error());
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(config_.roadmap_file).parent_path(), ec);
    if (Status s = saveRoadmap(*roadmap, config_.roadmap_file); !s) throw std::runtime_error(s.error());
  }
  if (!roadmap) throw std::runtime_error(roadmap.error());
  ROS_INFO_STREAM("prmce_planner: loaded " << roadmap->nodes.size() << " nodes, " << roadmap->edges.size()
                                           << " edges in " << (ros::WallTime::now() - t0).toSec() << " s");
  planner_ = std::make_unique<PrmcePlanner>(*arm_, std::move(roadmap).value(), config_.online);

  roadmap_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("roadmap_markers", 1, true);
  markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("markers", 1, true);
  path_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("path_markers", 1, true);
  for (const JointVector& q : planner_->roadmap().nodes) {
    node_flange_.push_back(arm_->framesInBase(q)[kFlangeFrame - 1].translation());
  }
  std::vector<std::string> topics{"chamber_cloud"};
  pnh.param("cloud_topics", topics, topics);
  for (const std::string& t : topics) cloud_subs_.push_back(nh.subscribe(t, 2, &PrmcePlannerNode::onCloud, this));
  plan_srv_ = nh.advertiseService("plan_path", &PrmcePlannerNode::onPlan, this);
  clear_srv_ = nh.advertiseService("clear_occupancy", &PrmcePlannerNode::onClear, this);
  add_srv_ = nh.advertiseService("add_obstacle_points", &PrmcePlannerNode::onAddPoints, this);
  publishRoadmap();
  publishOccupancy();
}

void PrmcePlannerNode::onCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
  if (msg->header.frame_id != frame_id_) {
    ROS_WARN_STREAM_THROTTLE(
        5.0, "prmce_planner: ignoring cloud in frame '" << msg->header.frame_id << "', expected '" << frame_id_ << "'");
    return;
  }
  bool has_xyz = false;
  for (const auto& f : msg->fields) has_xyz = has_xyz || f.name == "x";
  const size_t n = static_cast<size_t>(msg->width) * msg->height;
  if (!has_xyz || msg->point_step == 0 || msg->data.size() < n * msg->point_step) {
    ROS_WARN_THROTTLE(5.0, "prmce_planner: ignoring a malformed cloud (no x/y/z fields or short data)");
    return;
  }
  std::vector<float> xyz;
  xyz.reserve(3 * n);
  for (sensor_msgs::PointCloud2ConstIterator<float> x(*msg, "x"), y(*msg, "y"), z(*msg, "z"); x != x.end();
       ++x, ++y, ++z) {
    xyz.push_back(*x);
    xyz.push_back(*y);
    xyz.push_back(*z);
  }
  const PointInsertStats s = planner_->addObstaclePoints(xyz.data(), xyz.size() / 3, 3);
  ++occupancy_revision_;
  if (s.non_finite > 0 || s.outside_grid > 0) {
    ROS_INFO_STREAM_THROTTLE(5.0, "prmce_planner: cloud of " << s.points << " points: " << s.non_finite
                                                             << " non-finite skipped, " << s.outside_grid
                                                             << " outside the grid (not represented)");
  }
  ROS_DEBUG_STREAM("prmce_planner: " << s.newly_occupied << " new occupied cells, " << planner_->numBlockedEdges()
                                     << " edges blocked");
  publishOccupancy();
}

bool PrmcePlannerNode::onPlan(leaf_probe::PlanPath::Request& req, leaf_probe::PlanPath::Response& res) {
  Result<JointVector> start = fromRos(req.start);
  Result<JointVector> goal = fromRos(req.goal);
  if (!start || !goal) {
    res.success = false;
    res.message = "invalid request: " + (start ? goal.error() : start.error());
    return true;
  }
  res.occupancy_revision = occupancy_revision_;
  if (req.occupancy_revision != 0 && req.occupancy_revision != occupancy_revision_) {
    res.success = false;
    res.status = leaf_probe::PlanPath::Response::STALE_OCCUPANCY;
    res.message = "the occupancy is at revision " + std::to_string(occupancy_revision_) + ", the request expects " +
                  std::to_string(req.occupancy_revision) + " (another client or a cloud topic changed it)";
    return true;
  }
  const PlanResult r = planner_->plan(*start, *goal);
  toRos(r, res);
  if (r.ok()) publishPath(r.path);
  return true;
}

bool PrmcePlannerNode::onClear(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
  planner_->clearOccupancy();
  ++occupancy_revision_;
  publishOccupancy();
  return true;
}

bool PrmcePlannerNode::onAddPoints(leaf_probe::AddObstaclePoints::Request& req,
                                   leaf_probe::AddObstaclePoints::Response& res) {
  const ros::WallTime t0 = ros::WallTime::now();
  res.roadmap_hash = planner_->roadmap().hash;
  res.roadmap_nodes = planner_->roadmap().nodes.size();
  auto points = fromRosXyz(req.points_xyz);
  if (!points) {
    res.success = false;
    res.message = "add_obstacle_points: " + points.error();
    return true;
  }
  // clear_first: the occupancy becomes exactly these points, reached by changing only the cells that differ (the
  // segment cache keeps the verdicts of unchanged regions).
  const PointInsertStats s =
      req.clear_first ? planner_->setObstaclePoints(*points) : planner_->addObstaclePoints(*points);
  ++occupancy_revision_;
  res.success = true;
  res.points = s.points;
  res.non_finite = s.non_finite;
  res.outside_grid = s.outside_grid;
  res.newly_occupied = s.newly_occupied;
  res.occupied_cells = planner_->occupancy().occupiedCells().size();
  res.blocked_edges = planner_->numBlockedEdges();
  res.occupancy_revision = occupancy_revision_;
  res.update_ms = (ros::WallTime::now() - t0).toSec() * 1e3;
  publishOccupancy();
  return true;
}

void PrmcePlannerNode::publishRoadmap() {
  const Roadmap& rm = planner_->roadmap();
  const std::vector<Eigen::Vector3d>& flange = node_flange_;
  visualization_msgs::Marker edges =
      marker(frame_id_, "roadmap_edges", visualization_msgs::Marker::LINE_LIST, 0.5f, 0.5f, 0.5f, 0.3f);
  for (const auto& e : rm.edges) {
    edges.points.push_back(toRosPoint(flange[e[0]]));
    edges.points.push_back(toRosPoint(flange[e[1]]));
  }
  visualization_msgs::MarkerArray out;
  out.markers.push_back(edges);
  roadmap_pub_.publish(out);
}

void PrmcePlannerNode::publishOccupancy() {
  const Roadmap& rm = planner_->roadmap();
  const OccupancyGrid& occ = planner_->occupancy();
  visualization_msgs::Marker cells =
      marker(frame_id_, "occupied_cells", visualization_msgs::Marker::CUBE_LIST, 1.0f, 0.6f, 0.0f, 0.5f);
  cells.scale.x = cells.scale.y = cells.scale.z = occ.geometry().cellSize();
  for (uint32_t c : occ.occupiedCells()) cells.points.push_back(toRosPoint(occ.geometry().cellCenter(c)));
  visualization_msgs::Marker blocked =
      marker(frame_id_, "blocked_edges", visualization_msgs::Marker::LINE_LIST, 1.0f, 0.0f, 0.0f, 0.35f);
  blocked.scale.x = blocked_edge_width_m_;
  if (!blocked_edges_) blocked.action = visualization_msgs::Marker::DELETE;
  for (size_t e = 0; e < rm.edges.size() && blocked_edges_; ++e) {
    if (!planner_->edgeBlocked(e)) continue;
    blocked.points.push_back(toRosPoint(node_flange_[rm.edges[e][0]]));
    blocked.points.push_back(toRosPoint(node_flange_[rm.edges[e][1]]));
  }
  visualization_msgs::MarkerArray out;
  out.markers.push_back(cells);
  out.markers.push_back(blocked);
  markers_pub_.publish(out);
}

void PrmcePlannerNode::publishPath(const std::vector<JointVector>& path) {
  visualization_msgs::Marker line =
      marker(frame_id_, "last_path", visualization_msgs::Marker::LINE_STRIP, 0.0f, 0.8f, 0.2f, 1.0f);
  line.scale.x = 3 * kLineWidthM;
  for (size_t s = 0; s + 1 < path.size(); ++s) {
    for (int i = 0; i <= kPathSamplesPerSegment; ++i) {
      const JointVector q = path[s] + (path[s + 1] - path[s]) * (static_cast<double>(i) / kPathSamplesPerSegment);
      line.points.push_back(toRosPoint(arm_->framesInBase(q)[kFlangeFrame - 1].translation()));
    }
  }
  visualization_msgs::MarkerArray out;
  out.markers.push_back(line);
  path_pub_.publish(out);
}

}  // namespace leaf_probe
