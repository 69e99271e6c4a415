// The job's planning and segmentation over the node suite (the product's default in probe_coordinator):
//  - RosMotionPlanner (MotionPlanner): prmce_planner's `add_obstacle_points` (the job's fused points, exactly;
//    acknowledged with the occupancy's revision) and `plan_path` (naming that revision: a plan never runs against
//    occupancy the job has not seen acknowledged: a stale node gets the job's points again, then the plan is asked
//    again); the node must plan on the job's roadmap (hash checked);
//  - RosLeafSegmentation (LeafSegmentationProvider): leaf_segmenter's `segment_leaves`, the whole LeafSegmentation
//    back (ros/service_conversions.h).
// Every call has a wall-clock timeout; a missing, dead or silent service is an error naming it. Each call's round
// trip is timed next to the node's own compute time, so the transport overhead can be reported (transportReport).
#pragma once

#include <ros/ros.h>

#include <memory>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/leaf_segmentation_provider.h"
#include "leaf_probe/probing/motion_planner.h"

namespace leaf_probe {

struct RosJobServicesConfig {
  std::string plan_service = "plan_path";
  std::string obstacles_service = "add_obstacle_points";
  std::string segment_service = "segment_leaves";
  /// Wall seconds for the services to appear (prmce_planner may be building its roadmap first).
  double connect_timeout_s = 300.0;
  double plan_timeout_s = 10.0;       ///< wall seconds per plan_path call
  double obstacles_timeout_s = 30.0;  ///< wall seconds per add_obstacle_points call
  double segment_timeout_s = 60.0;    ///< wall seconds per segment_leaves call
};

/// Round trips of one service next to the server's own compute time (ms), one entry per successful call.
struct ServiceCallTimes {
  std::string service;
  std::vector<double> round_trip_ms;
  std::vector<double> server_ms;
  /// "<service>: N calls, round trip median a ms (p95 b), server c ms (p95 d), transport (round trip - server) median
  /// e ms (p95 f)"; "<service>: no calls" when there were none.
  std::string report() const;
};

class RosMotionPlanner : public MotionPlanner {
 public:
  /// Waits for plan_path and add_obstacle_points; fails naming the one that did not appear.
  static Result<std::unique_ptr<RosMotionPlanner>> connect(ros::NodeHandle& nh, const RosJobServicesConfig& config);
  /// Clears the node's occupancy and checks that it plans on the job's roadmap (same hash, same size).
  Status checkRoadmap(uint64_t roadmap_hash, size_t roadmap_nodes);

  Status clearOccupancy() override;
  Result<PointInsertStats> addObstaclePoints(const std::vector<Eigen::Vector3d>& points) override;
  /// One add_obstacle_points call with clear_first (the node changes only the cells that differ).
  Result<PointInsertStats> setObstaclePoints(const std::vector<Eigen::Vector3d>& points) override;
  PlanResult plan(const JointVector& start, const JointVector& goal) override;

  const ServiceCallTimes& planTimes() const { return plan_times_; }
  /// Times the job's points were sent again because the node's occupancy was not the job's (stale or failed).
  size_t resyncs() const { return resyncs_; }
  const ServiceCallTimes& obstacleTimes() const { return obstacle_times_; }

 private:
  RosMotionPlanner(ros::NodeHandle& nh, const RosJobServicesConfig& config);
  struct Update {
    PointInsertStats stats;
    uint64_t roadmap_hash = 0;
    uint64_t roadmap_nodes = 0;
  };
  Result<Update> update(bool clear_first, const std::vector<Eigen::Vector3d>& points);

  ros::NodeHandle nh_;
  RosJobServicesConfig config_;
  ros::ServiceClient plan_client_, obstacles_client_;
  uint64_t revision_ = 0;
  std::vector<Eigen::Vector3d> job_points_;  ///< the occupancy the job set (clear + every add since)
  bool job_occupancy_known_ = false;
  size_t resyncs_ = 0;
  std::string occupancy_error_ = "the occupancy was never set";  ///< empty: plans may run
  ServiceCallTimes plan_times_, obstacle_times_;
};

class RosLeafSegmentation : public LeafSegmentationProvider {
 public:
  /// Waits for segment_leaves; fails naming it when it does not appear.
  static Result<std::unique_ptr<RosLeafSegmentation>> connect(ros::NodeHandle& nh, const RosJobServicesConfig& config);

  Result<LeafSegmentation> segment(const pcl::PointCloud<pcl::PointXYZ>& cloud, uint32_t plant_id) override;

  const ServiceCallTimes& segmentTimes() const { return segment_times_; }

 private:
  RosLeafSegmentation(ros::NodeHandle& nh, const RosJobServicesConfig& config);

  ros::NodeHandle nh_;
  RosJobServicesConfig config_;
  ros::ServiceClient client_;
  ServiceCallTimes segment_times_;
};

}  // namespace leaf_probe
