// ur_driver under sim time with the fake controller 4x faster than wall time.
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <leaf_probe/ExecutePathAction.h>
#include <leaf_probe/RobotStatus.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>

#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <vector>

#include "spin_until.h"

namespace {

using leaf_probe::spinUntil;
using Client = actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>;

TEST(UrDriverSimTime, StampsAndMotionFollowTheControllersClock) {
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::Time::isSimTime());
  // The controller's own joint stream (truth, stamped with its clock): a driver state with the same joints must carry
  // the same stamp, since the declared epoch makes the mapping exact (a late /clock or a packet backlog would not).
  std::map<std::vector<double>, double> truth_stamps;
  std::vector<std::pair<std::vector<double>, double>> driver_stamps;
  auto truth_sub = nh.subscribe<sensor_msgs::JointState>(
      "fake_ur_controller/joint_states", 1000,
      [&](const sensor_msgs::JointStateConstPtr& m) { truth_stamps[m->position] = m->header.stamp.toSec(); });
  sensor_msgs::JointState last;
  double worst_stamp_offset_s = 0.0;
  int count = 0;
  auto sub = nh.subscribe<sensor_msgs::JointState>("joint_states", 1000, [&](const sensor_msgs::JointStateConstPtr& m) {
    last = *m;
    driver_stamps.emplace_back(m->position, m->header.stamp.toSec());
    if (++count > 20) {
      worst_stamp_offset_s = std::max(worst_stamp_offset_s, std::abs((ros::Time::now() - m->header.stamp).toSec()));
    }
  });
  leaf_probe::RobotStatus status;
  auto status_sub = nh.subscribe<leaf_probe::RobotStatus>(
      "robot_status", 10, [&](const leaf_probe::RobotStatusConstPtr& m) { status = *m; });
  Client client(nh, "execute_path", false);
  ASSERT_TRUE(spinUntil([&] { return client.isServerConnected() && status.ready && count > 50; }, 30.0))
      << status.not_ready_reason;

  // Simulated time runs faster than wall time (4x nominal; a loaded machine may fall behind, never ahead).
  const ros::Time sim_start = ros::Time::now();
  const ros::WallTime wall_start = ros::WallTime::now();
  spinUntil([] { return false; }, 1.0);
  const double ratio = (ros::Time::now() - sim_start).toSec() / (ros::WallTime::now() - wall_start).toSec();
  EXPECT_GT(ratio, 1.5);
  EXPECT_LT(ratio, 4.5);
  // Stamps from controller time are within a few simulated control periods of ROS time.
  EXPECT_LT(worst_stamp_offset_s, 0.1);
  std::cout << "figure: sim/wall " << ratio << ", worst |now - stamp| " << worst_stamp_offset_s << " s" << std::endl;

  leaf_probe::ExecutePathGoal goal;
  for (int k = 0; k < 3; ++k) {
    trajectory_msgs::JointTrajectoryPoint p;
    p.positions = last.position;
    p.positions[0] += 0.4 * k;
    p.positions[2] -= 0.3 * k;
    goal.trajectory.points.push_back(p);
  }
  const ros::WallTime sent = ros::WallTime::now();
  client.sendGoal(goal);
  ASSERT_TRUE(spinUntil([&] { return client.getState().isDone(); }, 60.0));
  const double wall_s = (ros::WallTime::now() - sent).toSec();
  const auto r = client.getResult();
  EXPECT_EQ(r->code, leaf_probe::ExecutePathResult::SUCCESS) << r->message;
  EXPECT_LT(r->final_joint_error_rad, 1e-3);
  EXPECT_GT(r->duration_s, 1.2 * wall_s) << "duration_s must be in (faster) ROS time";
  std::cout << "figure: path " << r->duration_s << " s ROS time in " << wall_s << " s wall" << std::endl;

  spinUntil([] { return false; }, 0.5);  // the last states of both streams
  size_t matched = 0, moving = 0;
  double worst_mismatch_s = 0.0;
  std::map<std::vector<double>, int> seen;
  for (const auto& d : driver_stamps) ++seen[d.first];
  for (const auto& [q, stamp] : driver_stamps) {
    const auto it = truth_stamps.find(q);
    if (it == truth_stamps.end() || seen[q] != 1) continue;  // standing still: the same joints at many instants
    ++matched;
    worst_mismatch_s = std::max(worst_mismatch_s, std::abs(stamp - it->second));
    moving += 1;
  }
  EXPECT_GT(moving, 100u) << "too few moving states matched between the driver and the controller's stream";
  EXPECT_LT(worst_mismatch_s, 1e-6) << "driver stamps differ from the controller's clock";
  std::cout << "figure: " << matched << " moving states, worst |driver stamp - controller stamp| " << worst_mismatch_s
            << " s" << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ur_driver_sim_time_itest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
