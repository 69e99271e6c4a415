// Service calls of the job's ROS adapters over persistent connections, with a wall-clock limit.
//
// roscpp's one-shot calls (ros::service::call) open a connection per call that the server closes after answering;
// under load the client can see the close before it has read the answer and report a call the server handled as
// failed (ros/ros_comm#1976; seen here as a failed /clear_map on a busy CI machine). A persistent connection is not
// closed by the server, so that race does not arise. roscpp's calls also have no time limit, and a node that hangs
// must not hang the job.
#pragma once

#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

/// Calls `name` through `client` (opened persistent when invalid; first waiting up to `appear_timeout_s`, ROS time,
/// for the service to appear when that is > 0) and waits at most `timeout_s` (wall) for the answer. A call still
/// running at the limit is abandoned (its thread owns a copy of the request and finishes on its own) and the client
/// is replaced, as it is after a failed call, so the next call starts on a fresh connection.
template <typename Service>
Status callPersistent(ros::NodeHandle& nh, ros::ServiceClient& client, const std::string& name, Service& srv,
                      double timeout_s, double appear_timeout_s = 0.0) {
  struct Call {
    std::mutex mutex;
    std::condition_variable done_cv;
    bool done = false;
    bool ok = false;
    Service srv;
  };
  const std::string resolved = nh.resolveName(name);
  const auto seconds = [](double s) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.2f", s);
    return std::string(text);
  };
  if (!client.isValid()) {
    if (appear_timeout_s > 0.0 && !ros::service::waitForService(resolved, ros::Duration(appear_timeout_s))) {
      return Error{"service " + resolved + " is not available (is its node running?)"};
    }
    client = nh.serviceClient<Service>(name, true);
  }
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
    client = ros::ServiceClient();
    return Error{"service " + resolved + " did not answer within " + seconds(timeout_s) + " s"};
  }
  if (!call->ok) {
    client = ros::ServiceClient();
    if (!ros::service::exists(resolved, false)) {
      return Error{"service " + resolved + " is not available (is its node running?)"};
    }
    return Error{"service " + resolved + " failed (its node died or refused the call)"};
  }
  srv.response = std::move(call->srv.response);
  return Status::Ok();
}

}  // namespace leaf_probe
