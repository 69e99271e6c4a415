<?xml version="1.0"?>
<package format="2">
  <name>leaf_probe</name>
  <version>0.1.0</version>
  <description>
    Collision-free robotic leaf probing with a UR10 in a plant growth chamber: Kinect V2 chamber mapping, plant
    separation, laser profilometer sweeps, leaf segmentation, probing-pose search and PRMCE real-time motion planning.
  </description>
  <maintainer email="leaf-probe@example.org">leaf_probe developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>message_filters</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>urdf</depend>
  <depend>pcl_conversions</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>boost</depend>
  <depend>libpcl-all-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>octomap</depend>
  <depend>embree</depend>
  <depend>urdfdom</depend>
  <depend>flann</depend>
  <build_depend>nlohmann-json</build_depend>

  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <!-- launch/sim_record.launch, launch/sim_replay.launch -->
  <exec_depend>rosbag</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>kdl_parser</test_depend>
  <test_depend>fcl</test_depend>
  <test_depend>ompl</test_depend>
</package>
