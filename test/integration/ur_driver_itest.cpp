// ur_driver against fake_ur_controller: each behaviour of docs/driver.md, judged by the fake controller's TRUE
// joint state (~joint_states) where it is about motion.
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <leaf_probe/ExecutePathAction.h>
#include <leaf_probe/RobotStatus.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <iostream>
#include <mutex>

#include "spin_until.h"

namespace {

using leaf_probe::spinUntil;
using Client = actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>;
using Result = leaf_probe::ExecutePathResult;

constexpr double kStartupTimeoutS = 30.0;
const std::vector<std::string> kNames = {"shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                         "wrist_1_joint",      "wrist_2_joint",       "wrist_3_joint"};

struct TrueSample {
  ros::WallTime received;
  std::vector<double> q, qd;
};

class UrDriverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    joint_sub_ = nh_.subscribe("joint_states", 200, &UrDriverTest::onJoints, this);
    true_sub_ = nh_.subscribe("fake_ur_controller/joint_states", 500, &UrDriverTest::onTrue, this);
    status_sub_ = nh_.subscribe("robot_status", 10, &UrDriverTest::onStatus, this);
    client_ = std::make_unique<Client>(nh_, "execute_path", false);
    ASSERT_TRUE(spinUntil([&] { return client_->isServerConnected(); }, kStartupTimeoutS)) << "no execute_path";
    ASSERT_TRUE(
        spinUntil([&] { return status_.ready && !last_true_.q.empty() && !driver_q_.empty(); }, kStartupTimeoutS))
        << "driver never ready: " << status_.not_ready_reason;
  }
  void onJoints(const sensor_msgs::JointState& msg) {
    driver_names_ = msg.name;
    driver_q_ = msg.position;
    driver_stamp_ = msg.header.stamp;
    ++driver_count_;
  }
  void onTrue(const sensor_msgs::JointState& msg) {
    last_true_ = TrueSample{ros::WallTime::now(), msg.position, msg.velocity};
    if (recording_) true_history_.push_back(last_true_);
  }
  void onStatus(const leaf_probe::RobotStatus& msg) { status_ = msg; }

  static double maxAbs(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
  }
  static double maxDiff(const std::vector<double>& a, const std::vector<double>& b) {
    double m = 0;
    for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
    return m;
  }
  /// Waits until the true arm is still and the driver's joint_states agree with it.
  std::vector<double> currentJoints() {
    EXPECT_TRUE(spinUntil([&] { return maxAbs(last_true_.qd) < 1e-6; }, 20.0)) << "the arm never came to rest";
    const int before = driver_count_;
    spinUntil([&] { return driver_count_ > before + 2; }, 5.0);
    return driver_q_;
  }
  leaf_probe::ExecutePathGoal pathGoal(const std::vector<std::vector<double>>& waypoints) {
    leaf_probe::ExecutePathGoal goal;
    goal.trajectory.joint_names = kNames;
    for (const auto& q : waypoints) {
      trajectory_msgs::JointTrajectoryPoint p;
      p.positions = q;
      goal.trajectory.points.push_back(p);
    }
    goal.speed_scale = 1.0;
    goal.mode = leaf_probe::ExecutePathGoal::MODE_MOVEJ;
    return goal;
  }
  /// A path from the current joints: waypoints offset by k * step on every joint.
  leaf_probe::ExecutePathGoal offsetPath(int waypoints, double step) {
    const auto q0 = currentJoints();
    std::vector<std::vector<double>> path;
    for (int k = 0; k < waypoints; ++k) {
      auto q = q0;
      for (size_t j = 0; j < q.size(); ++j) q[j] += (j % 2 ? -1.0 : 1.0) * step * k;
      path.push_back(q);
    }
    return pathGoal(path);
  }
  bool waitResult(double timeout_s) {
    return spinUntil([&] { return client_->getState().isDone(); }, timeout_s);
  }
  bool trigger(const std::string& service) {
    std_srvs::Trigger srv;
    return ros::service::call(service, srv) && srv.response.success;
  }
  bool waitMoving(double min_speed_rad_s = 0.2) {
    return spinUntil([&] { return !last_true_.qd.empty() && maxAbs(last_true_.qd) > min_speed_rad_s; }, 10.0);
  }

  ros::NodeHandle nh_;
  ros::Subscriber joint_sub_, true_sub_, status_sub_;
  std::unique_ptr<Client> client_;
  std::vector<std::string> driver_names_;
  std::vector<double> driver_q_;
  ros::Time driver_stamp_;
  int driver_count_ = 0;
  TrueSample last_true_;
  bool recording_ = false;
  std::deque<TrueSample> true_history_;
  leaf_probe::RobotStatus status_;
};

TEST_F(UrDriverTest, PublishesJointStatesAndStatus) {
  EXPECT_EQ(driver_names_, kNames);
  const auto q = currentJoints();
  EXPECT_LT(maxDiff(q, last_true_.q), 1e-9);
  EXPECT_TRUE(status_.connected);
  EXPECT_EQ(status_.robot_mode, "RUNNING");
  EXPECT_EQ(status_.safety_mode, "NORMAL");
  EXPECT_GE(status_.state_age_s, 0.0);
  EXPECT_LT(status_.state_age_s, 0.1);
  if (status_.state_interface == "rtde") {
    EXPECT_EQ(status_.packet_layout, "rtde v2");
  } else {
    EXPECT_NE(status_.packet_layout.find("1108"), std::string::npos) << status_.packet_layout;
  }
  // Rate: the controller's 125 Hz (wide band for a loaded machine, but a stalled or doubled stream fails).
  const int before = driver_count_;
  const ros::WallTime start = ros::WallTime::now();
  spinUntil([] { return false; }, 1.0);
  const double rate = (driver_count_ - before) / (ros::WallTime::now() - start).toSec();
  EXPECT_GT(rate, 80.0);
  EXPECT_LT(rate, 170.0);
  // Stamps: controller time mapped to ROS time (wall time here), within a few ms of now.
  EXPECT_LT(std::abs((ros::Time::now() - driver_stamp_).toSec()), 0.05);
}

TEST_F(UrDriverTest, ExecutesAMultiWaypointPath) {
  auto goal = offsetPath(5, 0.08);
  const auto last = goal.trajectory.points.back().positions;
  std::vector<uint32_t> feedback_index;
  client_->sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                    [&](const leaf_probe::ExecutePathFeedbackConstPtr& f) {
                      feedback_index.push_back(f->waypoint_index);
                      EXPECT_EQ(f->waypoints, 5u);
                    });
  ASSERT_TRUE(waitResult(60.0));
  const auto result = client_->getResult();
  EXPECT_EQ(result->code, Result::SUCCESS) << result->message;
  EXPECT_TRUE(result->success);
  EXPECT_LT(result->final_joint_error_rad, 1e-3);
  EXPECT_GT(result->duration_s, 0.1);
  spinUntil([] { return false; }, 0.1);
  EXPECT_LT(maxDiff(last_true_.q, last), 1e-3) << "the true arm is not at the last waypoint";
  std::cout << "figure: path final error (driver) " << result->final_joint_error_rad << " rad, (true) "
            << maxDiff(last_true_.q, last) << " rad" << std::endl;
  ASSERT_FALSE(feedback_index.empty());
  EXPECT_TRUE(std::is_sorted(feedback_index.begin(), feedback_index.end()));
  EXPECT_GE(feedback_index.back(), 3u);
}

TEST_F(UrDriverTest, DensePathsStreamServojAndMovelRuns) {
  // AUTO on a dense path (40 steps of 0.005 rad): servoj; then MOVEL back along a coarse path.
  auto dense = offsetPath(40, 0.005);
  dense.mode = leaf_probe::ExecutePathGoal::MODE_AUTO;
  const auto dense_last = dense.trajectory.points.back().positions;
  client_->sendGoal(dense);
  ASSERT_TRUE(waitResult(60.0));
  EXPECT_EQ(client_->getResult()->code, Result::SUCCESS) << client_->getResult()->message;
  spinUntil([] { return false; }, 0.1);
  EXPECT_LT(maxDiff(last_true_.q, dense_last), 1e-3);
  auto coarse = offsetPath(3, -0.1);
  coarse.mode = leaf_probe::ExecutePathGoal::MODE_MOVEL;
  const auto coarse_last = coarse.trajectory.points.back().positions;
  client_->sendGoal(coarse);
  ASSERT_TRUE(waitResult(60.0));
  EXPECT_EQ(client_->getResult()->code, Result::SUCCESS) << client_->getResult()->message;
  spinUntil([] { return false; }, 0.1);
  EXPECT_LT(maxDiff(last_true_.q, coarse_last), 1e-3);
}

TEST_F(UrDriverTest, RejectsBadPathsWithoutMoving) {
  const auto q0 = currentJoints();
  auto expectRejected = [&](leaf_probe::ExecutePathGoal goal, const std::string& what, uint8_t code) {
    client_->sendGoal(goal);
    ASSERT_TRUE(waitResult(10.0)) << what;
    const auto r = client_->getResult();
    EXPECT_EQ(r->code, code) << what << ": " << r->message;
    EXPECT_FALSE(r->success);
    EXPECT_NE(r->message.find(what), std::string::npos) << r->message;
  };
  auto nan_goal = pathGoal({q0, q0});
  nan_goal.trajectory.points[1].positions[2] = std::nan("");
  expectRejected(nan_goal, "not finite", Result::REJECTED);
  auto count_goal = pathGoal({q0, q0});
  count_goal.trajectory.points[1].positions.pop_back();
  expectRejected(count_goal, "joint positions", Result::REJECTED);
  auto limit_goal = pathGoal({q0, q0});
  limit_goal.trajectory.points[1].positions[0] = 7.0;
  expectRejected(limit_goal, "outside", Result::REJECTED);
  auto jump_goal = pathGoal({q0, q0});
  jump_goal.trajectory.points[1].positions[4] += 3.5;
  expectRejected(jump_goal, "jumps", Result::REJECTED);
  auto away = q0;
  away[1] += 0.3;
  expectRejected(pathGoal({away, q0}), "from the current joints", Result::REJECTED);
  auto names_goal = pathGoal({q0});
  names_goal.trajectory.joint_names[2] = "knee_joint";
  expectRejected(names_goal, "missing", Result::REJECTED);
  spinUntil([] { return false; }, 0.3);
  EXPECT_LT(maxDiff(last_true_.q, q0), 1e-9) << "a rejected path moved the arm";
  EXPECT_LT(maxAbs(last_true_.qd), 1e-9);
}

TEST_F(UrDriverTest, SecondGoalIsRejectedAndCancelHaltsWithin100ms) {
  auto goal = offsetPath(2, 1.2);  // one 1.2 rad segment: a trapezoid that reaches the 1 rad/s cruise
  client_->sendGoal(goal);
  ASSERT_TRUE(waitMoving(0.95));  // cruising at the driver's joint speed (1 rad/s)
  Client second(nh_, "execute_path", false);
  ASSERT_TRUE(spinUntil([&] { return second.isServerConnected(); }, 10.0));
  second.sendGoal(pathGoal({driver_q_, driver_q_}));
  ASSERT_TRUE(spinUntil([&] { return second.getState().isDone(); }, 10.0));
  EXPECT_EQ(second.getState(), actionlib::SimpleClientGoalState::REJECTED);
  EXPECT_EQ(second.getResult()->code, Result::REJECTED);
  EXPECT_FALSE(client_->getState().isDone()) << "the running goal must go on";

  true_history_.clear();
  recording_ = true;
  const ros::WallTime cancelled = ros::WallTime::now();
  client_->cancelGoal();
  ASSERT_TRUE(waitResult(10.0));
  // The driver reports the cancel once its own still threshold is met; the true joints reach exact standstill a
  // sample or two later, so the record runs on a little past the result (the halt time is still measured).
  spinUntil([&] { return (ros::WallTime::now() - cancelled).toSec() > 0.2; }, 1.0);
  recording_ = false;
  EXPECT_EQ(client_->getResult()->code, Result::CANCELLED) << client_->getResult()->message;
  double halted_after = 1e9;
  for (const auto& s : true_history_) {
    if (maxAbs(s.qd) < 1e-6) {
      halted_after = (s.received - cancelled).toSec();
      break;
    }
  }
  EXPECT_LT(halted_after, 0.1) << "the arm kept moving after the cancel";
  std::cout << "figure: cancel -> arm still: " << halted_after * 1000.0 << " ms" << std::endl;
  ASSERT_FALSE(true_history_.empty());
}

TEST_F(UrDriverTest, ProtectiveStopMidPathIsReportedWithin100ms) {
  client_->sendGoal(offsetPath(3, 0.5));
  ASSERT_TRUE(waitMoving());
  std_srvs::Trigger srv;
  const ros::WallTime injected = ros::WallTime::now();
  ASSERT_TRUE(ros::service::call("fake_ur_controller/inject_protective_stop", srv));
  ASSERT_TRUE(waitResult(10.0));
  const double reported_after = (ros::WallTime::now() - injected).toSec();
  const auto r = client_->getResult();
  EXPECT_EQ(r->code, Result::PROTECTIVE_STOP) << r->message;
  EXPECT_LT(reported_after, 0.1);
  std::cout << "figure: protective stop -> result: " << reported_after * 1000.0 << " ms" << std::endl;
  // Not ready until unlocked; motion refused meanwhile.
  ASSERT_TRUE(spinUntil([&] { return !status_.ready; }, 5.0));
  EXPECT_NE(status_.not_ready_reason.find("protective stop"), std::string::npos) << status_.not_ready_reason;
  client_->sendGoal(offsetPath(2, 0.05));
  ASSERT_TRUE(waitResult(10.0));
  EXPECT_EQ(client_->getResult()->code, Result::NOT_READY) << client_->getResult()->message;
  EXPECT_TRUE(trigger("unlock_protective_stop"));
  EXPECT_TRUE(spinUntil([&] { return status_.ready; }, 5.0)) << status_.not_ready_reason;
}

TEST_F(UrDriverTest, DroppedConnectionIsReportedThenRecovered) {
  client_->sendGoal(offsetPath(3, 0.5));
  ASSERT_TRUE(waitMoving());
  const uint64_t connections = status_.connections;
  std_srvs::Trigger srv;
  ASSERT_TRUE(ros::service::call("fake_ur_controller/drop_connections", srv));
  ASSERT_TRUE(waitResult(10.0));
  EXPECT_EQ(client_->getResult()->code, Result::CONNECTION_LOST) << client_->getResult()->message;
  EXPECT_NE(client_->getResult()->message.find("connection lost"), std::string::npos);
  // Reconnects by itself (same node), then moves again.
  ASSERT_TRUE(spinUntil([&] { return status_.ready && status_.connections > connections; }, 15.0))
      << status_.not_ready_reason;
  client_->sendGoal(offsetPath(3, 0.05));
  ASSERT_TRUE(waitResult(60.0));
  EXPECT_EQ(client_->getResult()->code, Result::SUCCESS) << client_->getResult()->message;
}

TEST_F(UrDriverTest, StaleStateBlocksMotion) {
  const auto q0 = currentJoints();
  std_srvs::SetBool pause;
  pause.request.data = true;
  ASSERT_TRUE(ros::service::call("fake_ur_controller/pause_state_streams", pause));
  ASSERT_TRUE(spinUntil([&] { return !status_.ready; }, 2.0));
  EXPECT_NE(status_.not_ready_reason.find("stale"), std::string::npos) << status_.not_ready_reason;
  EXPECT_TRUE(status_.connected);
  auto goal = pathGoal({q0, q0});
  goal.trajectory.points[1].positions[0] += 0.2;
  client_->sendGoal(goal);
  ASSERT_TRUE(waitResult(10.0));
  EXPECT_EQ(client_->getResult()->code, Result::NOT_READY) << client_->getResult()->message;
  EXPECT_NE(client_->getResult()->message.find("stale"), std::string::npos) << client_->getResult()->message;
  spinUntil([] { return false; }, 0.3);
  EXPECT_LT(maxDiff(last_true_.q, q0), 1e-9) << "motion was sent on a stale state";
  pause.request.data = false;
  ASSERT_TRUE(ros::service::call("fake_ur_controller/pause_state_streams", pause));
  EXPECT_TRUE(spinUntil([&] { return status_.ready; }, 5.0)) << status_.not_ready_reason;
}

TEST_F(UrDriverTest, StopServiceAndDashboardServices) {
  client_->sendGoal(offsetPath(3, 0.5));
  ASSERT_TRUE(waitMoving());
  EXPECT_TRUE(trigger("stop"));
  ASSERT_TRUE(waitResult(10.0));
  EXPECT_EQ(client_->getResult()->code, Result::CANCELLED) << client_->getResult()->message;
  EXPECT_TRUE(spinUntil([&] { return maxAbs(last_true_.qd) < 1e-6; }, 1.0));
  // Power off: not ready with the reason; power on + brake release: ready again.
  EXPECT_TRUE(trigger("power_off"));
  ASSERT_TRUE(spinUntil([&] { return status_.robot_mode == "POWER_OFF"; }, 5.0));
  EXPECT_FALSE(status_.ready);
  EXPECT_NE(status_.not_ready_reason.find("POWER_OFF"), std::string::npos);
  EXPECT_TRUE(trigger("power_on"));
  EXPECT_TRUE(trigger("brake_release"));
  EXPECT_TRUE(spinUntil([&] { return status_.ready; }, 5.0)) << status_.not_ready_reason;
  EXPECT_FALSE(trigger("unlock_protective_stop"));  // no protective stop: the dashboard says so, success false
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ur_driver_itest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
