#include "leaf_probe/ros/probe_coordinator.h"

#include <ros/package.h>

#include <cstdio>
#include <stdexcept>

#include "leaf_probe/sim/simulated_job.h"

namespace leaf_probe {

ProbeCoordinator::ProbeCoordinator(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
  std::string mode = "simulated";
  pnh.param<std::string>("mode", mode, mode);
  if (mode != "simulated") {
    throw std::invalid_argument("~mode '" + mode +
                                "' is not available: only 'simulated' runs today (the real-robot hardware adapter "
                                "over ur_driver and the sensor nodes is not written yet)");
  }
  pnh.param<std::string>("scene", scene_, "mockup_four_plants");
  pnh.param<std::string>("config_dir", config_dir_, ros::package::getPath("leaf_probe") + "/config");
  pnh.param("roadmap_nodes", roadmap_nodes_, 0);
  pnh.param("max_candidates_per_segment", max_candidates_per_segment_, 0);
  if (roadmap_nodes_ < 0 || max_candidates_per_segment_ < 0) {
    throw std::invalid_argument("~roadmap_nodes and ~max_candidates_per_segment must not be negative");
  }
  progress_pub_ = pnh.advertise<leaf_probe::JobProgress>("progress", 100);
  run_job_srv_ = nh.advertiseService("run_job", &ProbeCoordinator::onRunJob, this);
}

bool ProbeCoordinator::onRunJob(leaf_probe::RunJob::Request& request, leaf_probe::RunJob::Response& response) {
  if (running_.exchange(true)) {
    response.success = false;
    response.message = "a job is already running";
    return true;
  }
  SimulatedJobOptions options;
  options.config_dir = config_dir_;
  options.scene = scene_;
  options.out = request.results_dir;
  options.resume = request.resume;
  options.probe = request.probe;
  options.plants = static_cast<int>(request.num_plants);
  options.roadmap_nodes = roadmap_nodes_;
  if (max_candidates_per_segment_ > 0) {
    const int limit = max_candidates_per_segment_;
    options.job_overrides = [limit](ProbeJobConfig& c) { c.max_candidates_per_segment = limit; };
  }
  uint32_t steps = 0;
  options.progress = [&](const std::string& text) {
    leaf_probe::JobProgress msg;
    msg.stage = text.substr(0, text.find(':'));
    msg.done = ++steps;
    // Probing lines say "probing: segment k/N ...": progress in segments.
    unsigned k = 0, n = 0;
    if (msg.stage == "probing" && std::sscanf(text.c_str(), "probing: segment %u/%u", &k, &n) == 2) {
      msg.done = k;
      msg.total = n;
    }
    msg.message = text;
    progress_pub_.publish(msg);
    ROS_INFO_STREAM("probe_coordinator: " << text);
  };
  if (options.out.empty()) {
    response.success = false;
    response.message = "results_dir must be set (a job never writes into a folder it was not given)";
    running_ = false;
    return true;
  }
  auto result = runSimulatedJob(options);
  running_ = false;
  response.results_dir = options.out;
  if (!result) {
    response.success = false;
    response.message = result.error();
    return true;
  }
  response.attempted = static_cast<uint32_t>(result->summary.attempts.size());
  response.probed = static_cast<uint32_t>(result->summary.segments_probed);
  response.success = result->audit.colliding_paths == 0;
  response.message = result->report;
  return true;
}

}  // namespace leaf_probe
