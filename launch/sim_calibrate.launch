<!-- calibrate.launch against mock hardware: the fake UR controller in simulated time, the simulated Kinect and
     profilometer rendering the empty chamber with the calibration fixture at the TRUE poses (the world's mounts and
     errors of config/sim.yaml), ur_driver over TCP and calibration_routine (~mode driver), which compares its
     results with the world truth in out_dir/calibration_report.json. The files go to install_dir (default: a
     folder beside the sessions, not config/calibration).
       roslaunch leaf_probe sim_calibrate.launch port_base:=35002 out_dir:=/tmp/leaf_probe_calibration
       rosservice call /calibration_routine/run_profilometer -->
<launch>
  <arg name="out_dir" default="/tmp/leaf_probe_calibration"/>
  <arg name="install_dir" default="$(arg out_dir)/calibration"/>
  <arg name="force" default="false"/>
  <arg name="port_base" default="30002" doc="URScript port of the fake controller; the others follow it"/>
  <arg name="time_scale" default="4.0"/>
  <arg name="routine_config" default="$(find leaf_probe)/config/calibration_routine.yaml"/>
  <arg name="tcp_taught_file" default=""/>
  <arg name="handeye_poses" default="0"/>
  <arg name="lines_per_plate" default="0"/>
  <arg name="time_offset_plates" default="-1"/>
  <arg name="encoders" default="true"
       doc="the fake controller reports the joints with sim.yaml's encoder offsets and noise (false: the true joints)"/>

  <param name="/use_sim_time" value="true"/>
  <!-- The fake controller is the clock (/clock = epoch + controller time): the driver stamps exactly. -->
  <param name="ur_driver/clock_epoch_param" value="/fake_ur_controller/clock_epoch_s"/>
  <include file="$(find leaf_probe)/launch/sim_hardware.launch">
    <arg name="scene" value="empty_chamber"/>
    <arg name="fixture" value="$(arg routine_config)"/>
    <arg name="port_base" value="$(arg port_base)"/>
    <arg name="time_scale" value="$(arg time_scale)"/>
    <arg name="kinect_rate_hz" value="5"/>
    <arg name="audit" value="false"/>  <!-- no leaves to score; the routine checks its own moves -->
    <arg name="encoders" value="$(arg encoders)"/>
  </include>
  <!-- As sim.launch: the fake controller shares this PC's cores; under load its state stream can pause a few hundred
       ms without the link being dead (the real controller keeps config/ur_driver.yaml's limit). -->
  <param name="ur_driver/stale_after_s" value="1.0"/>
  <include file="$(find leaf_probe)/launch/calibrate.launch">
    <arg name="robot_ip" value="127.0.0.1"/>
    <arg name="urscript_port" value="$(arg port_base)"/>
    <arg name="dashboard_port" value="$(eval arg('port_base') - 3)"/>
    <arg name="out_dir" value="$(arg out_dir)"/>
    <arg name="routine_config" value="$(arg routine_config)"/>
    <arg name="install_dir" value="$(arg install_dir)"/>
    <arg name="force" value="$(arg force)"/>
    <arg name="tcp_taught_file" value="$(arg tcp_taught_file)"/>
    <arg name="routine_node" value="sim_calibration_routine"/>
    <arg name="world_truth" value="$(find leaf_probe)/config/sim.yaml"/>
    <arg name="handeye_poses" value="$(arg handeye_poses)"/>
    <arg name="lines_per_plate" value="$(arg lines_per_plate)"/>
    <arg name="time_offset_plates" value="$(arg time_offset_plates)"/>
  </include>
</launch>
