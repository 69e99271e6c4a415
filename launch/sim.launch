<!-- The default job through the node suite against mock hardware: the fake UR controller (the arm moves in
     simulated time inside its own speed and acceleration limits), the simulated Kinect and profilometer, the real
     ur_driver talking to the controller over TCP, robot_state_publisher on the driver's joint_states, kinect_mapper,
     sweep_assembler, prmce_planner, leaf_segmenter and probe_coordinator, which drives all of them only through
     their topics, services and actions. Start a job with
       rostopic pub -1 /run_job/goal leaf_probe/RunJobActionGoal "{goal: {results_dir: /tmp/leaf_probe_run}}"
     or scripts/demo ros (which also waits for the result and prints it).
     Simulated time runs time_scale times faster than the wall clock (/clock from the fake controller); 1 = real
     time. -->
<launch>
  <arg name="scene" default="mockup_four_plants" doc="the simulated chamber: a config/scenes name (mockup_four_plants, soybean_trifoliate, maize_twisted) or file"/>
  <arg name="time_scale" default="4.0" doc="simulated seconds per wall second (1 = real time)"/>
  <arg name="port_base" default="30002" doc="TCP ports of the fake UR controller: URScript port_base, realtime +1, RTDE +2, dashboard -3; keep below 32768 and apart for two simulations on one PC (not the ROS master's port: that is ROS_MASTER_URI)"/>
  <arg name="roadmap_nodes" default="0" doc="0 = config/planner.yaml (5000); prmce_planner and the job use the same"/>
  <arg name="planning" default="service" doc="service (prmce_planner) | in_process (inside probe_coordinator)"/>
  <arg name="segmentation" default="service" doc="service (leaf_segmenter) | in_process (inside probe_coordinator)"/>
  <arg name="max_candidates_per_segment" default="0" doc="0 = config/job.yaml"/>
  <arg name="rviz" default="false" doc="true: also start rviz with config/rviz/leaf_probe.rviz"/>
  <arg name="ground_truth_prefix" default="none" doc="write the true leaves and scene as PREFIX_{leaves,scene}.ply and PREFIX_labels.yaml; none = not written"/>
  <arg name="report" default="true" doc="scripts/report at the end of each job (report.html, figures)"/>
  <arg name="pipeline_required" default="true" doc="false: a pipeline node may die without ending the launch (fault tests)"/>
  <arg name="controller_required" default="true" doc="false: the fake UR controller may die without ending the launch (a robot's power loss, fault tests)"/>
  <arg name="world" default="$(find leaf_probe)/config/sim.yaml"
       doc="the simulated world (truth): the fake controller's encoders, stated in summary.json's world"/>
  <arg name="encoders" default="true" doc="false: the fake controller reports the true joints"/>
  <arg name="day" default="0" doc="the simulated world's day (growing plants, pots turned and moved)"/>
  <arg name="connect_timeout_s" default="30" doc="probe_coordinator: wall seconds for the driver and the services to appear at a goal's start"/>
  <arg name="service_timeout_s" default="60" doc="probe_coordinator: wall seconds for kinect_mapper's and sweep_assembler's services to appear during a job"/>
  <arg name="clock_rate_hz" default="25" doc="/clock messages per simulated second (0 = every control tick, 125 Hz); every node receives each one, so at a high time_scale fewer cost less CPU"/>
  <arg name="driver_style" default="sensor" doc="the simulated profilometer publishes as: sensor (lines stamped when taken) | keyence_experimental (as that ROS driver; the pipeline then takes arrival stamps and its frame; calibrate the time offset this way too: docs/driver.md)"/>

  <param name="/use_sim_time" value="true"/>
  <arg name="calibration" default="$(find leaf_probe)/config/calibration"
       doc="calibration files the pipeline believes (tf of the sensors and the probe tip); empty: the URDF's CAD values"/>
  <param if="$(eval calibration == '')" name="robot_description"
         textfile="$(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf"/>
  <param unless="$(eval calibration == '')" name="robot_description"
         command="$(find leaf_probe)/scripts/calibrated_urdf --urdf $(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf --calibration $(arg calibration)"/>

  <include file="$(find leaf_probe)/launch/sim_hardware.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="port_base" value="$(arg port_base)"/>
    <arg name="time_scale" value="$(arg time_scale)"/>
    <arg name="kinect_rate_hz" value="2"/>
    <arg name="ground_truth_prefix" value="$(arg ground_truth_prefix)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="encoders" value="$(arg encoders)"/>
    <arg name="day" value="$(arg day)"/>
    <arg name="clock_rate_hz" value="$(arg clock_rate_hz)"/>
    <arg name="controller_required" value="$(arg controller_required)"/>
    <arg name="driver_style" value="$(arg driver_style)"/>
  </include>
  <include file="$(find leaf_probe)/launch/ur_driver.launch">
    <arg name="robot_ip" value="127.0.0.1"/>
    <arg name="urscript_port" value="$(arg port_base)"/>
    <arg name="realtime_port" value="$(eval arg('port_base') + 1)"/>
    <arg name="rtde_port" value="$(eval arg('port_base') + 2)"/>
    <arg name="dashboard_port" value="$(eval arg('port_base') - 3)"/>
  </include>
  <!-- The fake controller shares this PC's cores with the whole pipeline: under load its state stream can pause a
       few hundred ms without the link being dead. The real controller keeps config/ur_driver.yaml's limit. -->
  <param name="ur_driver/stale_after_s" value="1.0"/>
  <!-- The fake controller is the clock (/clock = epoch + controller time): the driver stamps exactly. -->
  <param name="ur_driver/clock_epoch_param" value="/fake_ur_controller/clock_epoch_s"/>
  <include file="$(find leaf_probe)/launch/pipeline.launch">
    <arg name="hardware" value="ros"/>
    <arg name="connect_timeout_s" value="$(arg connect_timeout_s)"/>
    <arg name="service_timeout_s" value="$(arg service_timeout_s)"/>
    <arg name="world" value="$(arg scene) (simulated, node suite)"/>
    <arg name="chamber" value="$(arg scene)"/>
    <arg name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <arg name="max_candidates_per_segment" value="$(arg max_candidates_per_segment)"/>
    <arg name="report" value="$(arg report)"/>
    <arg name="planning" value="$(arg planning)"/>
    <arg name="segmentation" value="$(arg segmentation)"/>
    <arg name="required" value="$(arg pipeline_required)"/>
    <arg name="coordinator_type" value="sim_coordinator"/>
    <arg name="calibration" value="$(eval 'cad' if arg('calibration') == '' else arg('calibration'))"/>
    <arg name="profile_stamps" value="$(eval 'arrival' if arg('driver_style') == 'keyence_experimental' else 'none')"/>
    <arg name="profile_frame" value="$(eval 'profilometer_optical_frame' if arg('driver_style') == 'keyence_experimental' else 'none')"/>
    <arg name="audit_service" value="/sim_auditor/report"/>
    <arg name="score_service" value="/sim_auditor/score_probe"/>
    <arg name="world_truth" value="$(arg world)"/>
    <arg name="world_encoders" value="$(arg encoders)"/>
    <arg name="score_scene" value="$(arg scene)"/>
    <arg name="world_day" value="$(arg day)"/>
    <arg name="instrument_service" value="/sim_instrument/measure"/>
    <arg name="instrument_type" value="measure"/>
  </include>
  <node if="$(arg rviz)" name="rviz" pkg="leaf_probe" type="leaf_probe_rviz" args="-d $(find leaf_probe)/config/rviz/leaf_probe.rviz">
    <!-- Debian has no media_export, which rviz asks rospack for at start: config/rviz/packages has a stand-in. -->
    <env name="ROS_PACKAGE_PATH" value="$(find leaf_probe)/config/rviz/packages:$(optenv ROS_PACKAGE_PATH)"/>
  </node>
</launch>
