<!-- A finished (or interrupted) job's results folder in rviz: results_viewer reads it (a missing or truncated file
     is a warning, the rest is shown) and publishes job_markers and chamber_cloud latched, and the robot at home
     (robot.yaml home_rad) on joint_states for robot_state_publisher.
       roslaunch leaf_probe view_results.launch dir:=/tmp/leaf_probe_run -->
<launch>
  <arg name="dir" doc="the job's results folder"/>
  <arg name="rviz" default="true" doc="false: no rviz (results_viewer and robot_state_publisher only)"/>
  <arg name="config_dir" default="$(find leaf_probe)/config" doc="the configuration results_viewer reads (robot, probes)"/>
  <arg name="calibration" default="$(find leaf_probe)/config/calibration"
       doc="calibration files for the sensor and probe-tip joints (tf then carries them); empty: the URDF's CAD values"/>
  <param if="$(eval calibration == '')" name="robot_description"
         textfile="$(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf"/>
  <param unless="$(eval calibration == '')" name="robot_description"
         command="$(find leaf_probe)/scripts/calibrated_urdf --urdf $(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf --calibration $(arg calibration)"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node name="results_viewer" pkg="leaf_probe" type="results_viewer" output="screen" required="true">
    <param name="dir" value="$(arg dir)"/>
    <param name="config_dir" value="$(arg config_dir)"/>
  </node>
  <node if="$(arg rviz)" name="rviz" pkg="leaf_probe" type="leaf_probe_rviz" args="-d $(find leaf_probe)/config/rviz/leaf_probe.rviz">
    <!-- Debian has no media_export, which rviz asks rospack for at start: config/rviz/packages has a stand-in. -->
    <env name="ROS_PACKAGE_PATH" value="$(find leaf_probe)/config/rviz/packages:$(optenv ROS_PACKAGE_PATH)"/>
  </node>
</launch>
