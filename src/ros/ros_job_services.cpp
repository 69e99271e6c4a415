#include "leaf_probe/ros/ros_job_services.h"

#include <leaf_probe/AddObstaclePoints.h>
#include <leaf_probe/PlanPath.h>
#include <leaf_probe/SegmentLeaves.h>
#include <pcl_conversions/pcl_conversions.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>

#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/service_conversions.h"

namespace leaf_probe {

namespace {

using Clock = std::chrono::steady_clock;

std::string fmtMs(double ms) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.2f", ms);
  return text;
}

/// Median and 95th percentile (nearest rank) of `values`.
std::pair<double, double> medianP95(std::vector<double> values) {
  if (values.empty()) return {0.0, 0.0};
  std::sort(values.begin(), values.end());
  const auto at = [&](double q) {
    const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
    return values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
  };
  const size_t n = values.size();
  const double median = n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  return {median, at(0.95)};
}

/// Calls a persistent service client with a wall-clock timeout. A call still running when the timeout expires is
/// abandoned (its thread finishes on its own) and the client is replaced, so a later call starts afresh.
template <typename Service>
Status callWithTimeout(ros::NodeHandle& nh, ros::ServiceClient& client, const std::string& name, Service& srv,
                       double timeout_s) {
  struct Call {
    std::mutex mutex;
    std::condition_variable done_cv;
    bool done = false;
    bool ok = false;
    Service srv;
  };
  if (!client.isValid()) client = nh.serviceClient<Service>(name, true);
  auto call = std::make_shared<Call>();
  call->srv.request = std::move(srv.request);
  std::thread([call, client]() mutable {
    const bool ok = client.call(call->srv);
    std::lock_guard<std::mutex> lock(call->mutex);
    call->ok = ok;
    call->done = true;
    call->done_cv.notify_all();
  }).detach();
  std::unique_lock<std::mutex> lock(call->mutex);
  if (!call->done_cv.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return call->done; })) {
    client = nh.serviceClient<Service>(name, true);
    return Error{"service " + nh.resolveName(name) + " did not answer within " + fmtMs(timeout_s) + " s"};
  }
  if (!call->ok) {
    client = nh.serviceClient<Service>(name, true);
    if (!ros::service::exists(nh.resolveName(name), false)) {
      return Error{"service " + nh.resolveName(name) + " is not available (is its node running?)"};
    }
    return Error{"service " + nh.resolveName(name) + " failed (its node died or refused the call)"};
  }
  srv.response = std::move(call->srv.response);
  return Status::Ok();
}

Status waitFor(ros::NodeHandle& nh, const std::string& name, double timeout_s, const std::string& node) {
  if (ros::service::waitForService(nh.resolveName(name), ros::Duration(timeout_s))) return Status::Ok();
  return Error{"service " + nh.resolveName(name) + " did not appear within " + fmtMs(timeout_s) + " s (is " + node +
               " running?)"};
}

}  // namespace

std::string ServiceCallTimes::report() const {
  if (round_trip_ms.empty()) return service + ": no calls";
  std::vector<double> transport(round_trip_ms.size());
  for (size_t i = 0; i < transport.size(); ++i) transport[i] = round_trip_ms[i] - server_ms[i];
  const auto [rt_median, rt_p95] = medianP95(round_trip_ms);
  const auto [server_median, server_p95] = medianP95(server_ms);
  const auto [tr_median, tr_p95] = medianP95(transport);
  return service + ": " + std::to_string(round_trip_ms.size()) + " calls, round trip median " + fmtMs(rt_median) +
         " ms (p95 " + fmtMs(rt_p95) + "), in the node " + fmtMs(server_median) + " ms (p95 " + fmtMs(server_p95) +
         "), transport (round trip - node) median " + fmtMs(tr_median) + " ms (p95 " + fmtMs(tr_p95) + ")";
}

// ---------------------------------------------------------------------------------------------------------------

RosMotionPlanner::RosMotionPlanner(ros::NodeHandle& nh, const RosJobServicesConfig& config) : nh_(nh), config_(config) {
  plan_times_.service = nh_.resolveName(config_.plan_service);
  obstacle_times_.service = nh_.resolveName(config_.obstacles_service);
}

Result<std::unique_ptr<RosMotionPlanner>> RosMotionPlanner::connect(ros::NodeHandle& nh,
                                                                    const RosJobServicesConfig& config) {
  for (const std::string& name : {config.obstacles_service, config.plan_service}) {
    if (auto status = waitFor(nh, name, config.connect_timeout_s, "prmce_planner"); !status) {
      return Error{status.error()};
    }
  }
  std::unique_ptr<RosMotionPlanner> planner(new RosMotionPlanner(nh, config));
  planner->plan_client_ = nh.serviceClient<leaf_probe::PlanPath>(config.plan_service, true);
  planner->obstacles_client_ = nh.serviceClient<leaf_probe::AddObstaclePoints>(config.obstacles_service, true);
  return planner;
}

Result<RosMotionPlanner::Update> RosMotionPlanner::update(bool clear_first,
                                                          const std::vector<Eigen::Vector3d>& points) {
  occupancy_error_ = "the last occupancy update failed";
  leaf_probe::AddObstaclePoints srv;
  srv.request.clear_first = clear_first;
  srv.request.points_xyz = toRosXyz(points);
  const Clock::time_point t0 = Clock::now();
  if (auto status =
          callWithTimeout(nh_, obstacles_client_, config_.obstacles_service, srv, config_.obstacles_timeout_s);
      !status) {
    occupancy_error_ = status.error();
    return Error{status.error()};
  }
  const double round_trip_ms = msSince(t0);
  if (!srv.response.success) {
    occupancy_error_ = "prmce_planner: " + srv.response.message;
    return Error{occupancy_error_};
  }
  obstacle_times_.round_trip_ms.push_back(round_trip_ms);
  obstacle_times_.server_ms.push_back(srv.response.update_ms);
  revision_ = srv.response.occupancy_revision;
  occupancy_error_.clear();
  Update u;
  u.stats.points = srv.response.points;
  u.stats.non_finite = srv.response.non_finite;
  u.stats.outside_grid = srv.response.outside_grid;
  u.stats.newly_occupied = srv.response.newly_occupied;
  u.roadmap_hash = srv.response.roadmap_hash;
  u.roadmap_nodes = srv.response.roadmap_nodes;
  return u;
}

Status RosMotionPlanner::checkRoadmap(uint64_t roadmap_hash, size_t roadmap_nodes) {
  auto u = update(true, {});
  if (!u) return Error{u.error()};
  if (u->roadmap_hash != roadmap_hash || u->roadmap_nodes != roadmap_nodes) {
    char text[256];
    std::snprintf(text, sizeof(text),
                  "prmce_planner plans on another roadmap (%llu nodes, hash %016llx) than the job (%zu nodes, hash "
                  "%016llx): start it with the job's planner_config, robot_config and roadmap_nodes",
                  static_cast<unsigned long long>(u->roadmap_nodes), static_cast<unsigned long long>(u->roadmap_hash),
                  roadmap_nodes, static_cast<unsigned long long>(roadmap_hash));
    return Error{text};
  }
  return Status::Ok();
}

Status RosMotionPlanner::clearOccupancy() {
  job_points_.clear();
  job_occupancy_known_ = true;
  auto u = update(true, {});
  return u ? Status::Ok() : Status(Error{u.error()});
}

Result<PointInsertStats> RosMotionPlanner::addObstaclePoints(const std::vector<Eigen::Vector3d>& points) {
  job_points_.insert(job_points_.end(), points.begin(), points.end());
  auto u = update(false, points);
  if (!u) return Error{u.error()};
  return u->stats;
}

Result<PointInsertStats> RosMotionPlanner::setObstaclePoints(const std::vector<Eigen::Vector3d>& points) {
  job_points_ = points;
  job_occupancy_known_ = true;
  auto u = update(true, points);
  if (!u) return Error{u.error()};
  return u->stats;
}

PlanResult RosMotionPlanner::plan(const JointVector& start, const JointVector& goal) {
  // Every failure here is of the transport, not of planning: the job stops on it (rows kept, --resume continues).
  PlanResult failed;
  failed.status = PlanStatus::kPlannerUnavailable;
  // The node's occupancy is not the job's (an update failed, or it changed behind the job): send the job's points
  // again, once, and plan only when that was acknowledged.
  const auto resync = [&]() -> bool {
    if (!job_occupancy_known_) return false;
    ++resyncs_;
    return update(true, job_points_).ok();
  };
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!occupancy_error_.empty() && !resync()) {
      failed.message = "not planned: prmce_planner's occupancy is not the job's (" + occupancy_error_ + ")";
      return failed;
    }
    leaf_probe::PlanPath srv;
    srv.request.start = toRos(start);
    srv.request.goal = toRos(goal);
    srv.request.occupancy_revision = revision_;
    const Clock::time_point t0 = Clock::now();
    if (auto status = callWithTimeout(nh_, plan_client_, config_.plan_service, srv, config_.plan_timeout_s); !status) {
      failed.message = "prmce_planner: " + status.error();
      return failed;
    }
    const double round_trip_ms = msSince(t0);
    auto result = fromRos(srv.response);
    if (!result) {
      failed.message = "prmce_planner: " + result.error();
      if (srv.response.status != leaf_probe::PlanPath::Response::STALE_OCCUPANCY) return failed;
      occupancy_error_ = result.error();
      continue;
    }
    plan_times_.round_trip_ms.push_back(round_trip_ms);
    plan_times_.server_ms.push_back(result->total_ms);
    return std::move(result).value();
  }
  return failed;
}

// ---------------------------------------------------------------------------------------------------------------

RosLeafSegmentation::RosLeafSegmentation(ros::NodeHandle& nh, const RosJobServicesConfig& config)
    : nh_(nh), config_(config) {
  segment_times_.service = nh_.resolveName(config_.segment_service);
}

Result<std::unique_ptr<RosLeafSegmentation>> RosLeafSegmentation::connect(ros::NodeHandle& nh,
                                                                          const RosJobServicesConfig& config) {
  if (auto status = waitFor(nh, config.segment_service, config.connect_timeout_s, "leaf_segmenter"); !status) {
    return Error{status.error()};
  }
  std::unique_ptr<RosLeafSegmentation> segmentation(new RosLeafSegmentation(nh, config));
  segmentation->client_ = nh.serviceClient<leaf_probe::SegmentLeaves>(config.segment_service, true);
  return segmentation;
}

Result<LeafSegmentation> RosLeafSegmentation::segment(const pcl::PointCloud<pcl::PointXYZ>& cloud, uint32_t plant_id) {
  leaf_probe::SegmentLeaves srv;
  srv.request.plant_id = plant_id;
  const Clock::time_point t0 = Clock::now();
  pcl::toROSMsg(cloud, srv.request.cloud);
  srv.request.cloud.header.frame_id = "base_link";
  if (auto status = callWithTimeout(nh_, client_, config_.segment_service, srv, config_.segment_timeout_s); !status) {
    return Error{status.error()};
  }
  auto result = fromRos(srv.response);
  if (!result) return Error{"leaf_segmenter: " + result.error()};
  segment_times_.round_trip_ms.push_back(msSince(t0));
  segment_times_.server_ms.push_back(result->timings.total_ms);
  return result;
}

}  // namespace leaf_probe
