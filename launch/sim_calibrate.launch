<!-- calibrate.launch against mock hardware: the fake UR controller in simulated time, the simulated Kinect and
     profilometer rendering the empty chamber with the calibration fixture at the TRUE poses (the world's mounts and
     errors of config/sim.yaml), ur_driver over TCP and calibration_routine (~mode driver), which compares its
     results with the world truth in out_dir/calibration_report.json. The files go to install_dir (default: a
     folder beside the sessions, not config/calibration).
       roslaunch leaf_probe sim_calibrate.launch port_base:=35002 out_dir:=/tmp/leaf_probe_calibration
       rosservice call /calibration_routine/run_profilometer -->
<launch>
  <arg name="out_dir" default="/tmp/leaf_probe_calibration" doc="sessions, convergence plot, calibration_report.json"/>
  <arg name="install_dir" default="$(arg out_dir)/calibration" doc="where the results are installed (not config/calibration by default)"/>
  <arg name="force" default="false" doc="true: install the results even when worse by their own residuals"/>
  <arg name="port_base" default="30002" doc="URScript port of the fake controller; the others follow it"/>
  <arg name="time_scale" default="4.0" doc="simulated seconds per wall second (1 = real time)"/>
  <arg name="routine_config" default="$(find leaf_probe)/config/calibration_routine.yaml" doc="the pose sets and the calibration fixture (also put into the simulated world)"/>
  <arg name="tcp_taught_file" default="none" doc="the taught TCP joint poses; none = out_dir/tcp_taught_joints.yaml"/>
  <arg name="handeye_poses" default="0" doc="0 = routine_config"/>
  <arg name="lines_per_plate" default="0" doc="0 = routine_config"/>
  <arg name="time_offset_plates" default="-1" doc="plates swept there and back for the time offset; -1 = routine_config"/>
  <arg name="driver_style" default="sensor" doc="the simulated profilometer publishes as: sensor | keyence_experimental (stamped on arrival: the routine re-times the sweeps)"/>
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
    <arg name="driver_style" value="$(arg driver_style)"/>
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
    <arg name="profile_stamps" value="$(eval 'arrival' if arg('driver_style') == 'keyence_experimental' else 'acquisition')"/>
  </include>
</launch>
