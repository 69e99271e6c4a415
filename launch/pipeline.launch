<!-- The pipeline nodes of a probing job, shared by sim.launch (mock hardware) and bringup.launch (the real robot):
     robot_state_publisher on the driver's joint_states, kinect_mapper, sweep_assembler, prmce_planner (the job's
     plan_path; its occupancy is exactly the job's fused points, sent with add_obstacle_points, so it does not listen
     to chamber_cloud), leaf_segmenter (segment_leaves) and probe_coordinator. planning:=in_process or
     segmentation:=in_process keep that stage inside probe_coordinator instead. The driver and the sensors come from
     the including file. -->
<launch>
  <arg name="hardware" default="ros" doc="ros: the job drives the hardware through ROS | in_process: the simulated chamber inside probe_coordinator"/>
  <arg name="world" default="robot" doc="what the job runs against, recorded with the results (summary.json world)"/>
  <arg name="chamber" default="$(arg world)" doc="the chamber a study (run_job goal's study) belongs to"/>
  <arg name="roadmap_nodes" default="0" doc="0 = config/planner.yaml (5000); prmce_planner and the job use the same"/>
  <arg name="max_candidates_per_segment" default="0" doc="0 = config/job.yaml"/>
  <arg name="instrument_service" default="none" doc="called at every probing pose after the dwell; none = no instrument"/>
  <arg name="instrument_type" default="measure" doc="measure (leaf_probe/Measure: the reading is stored) | trigger (std_srvs/Trigger: the instrument only fires)"/>
  <arg name="config_dir" default="$(find leaf_probe)/config" doc="job, planner, perception and calibration configuration"/>
  <arg name="calibration" default="none" doc="the calibration files every node believes (the same folder as the URDF's); cad = the URDF's CAD values; none = config_dir/calibration"/>
  <arg name="calibration_dir" value="$(eval arg('config_dir') + '/calibration' if arg('calibration') == 'none' else arg('calibration'))"/>
  <arg name="report" default="true" doc="scripts/report at the end of each job (report.html, figures)"/>
  <arg name="planning" default="service" doc="service: prmce_planner's plan_path; in_process: inside probe_coordinator"/>
  <arg name="segmentation" default="service" doc="service: leaf_segmenter's segment_leaves; in_process: inside probe_coordinator"/>
  <arg name="required" default="true" doc="the launch ends when a pipeline node dies (false: fault tests)"/>
  <arg name="audit_service" default="none" doc="simulation only (sim_coordinator): sim_auditor's report service; none = no audit"/>
  <arg name="score_service" default="none" doc="simulation only: sim_auditor's score_probe service; none = not scored"/>
  <arg name="world_truth" default="none" doc="simulation only: the sim.yaml whose world (error sources) summary.json states; none = not stated"/>
  <arg name="world_encoders" default="true" doc="simulation only: false = the fake controller's encoders are exact"/>
  <arg name="score_scene" default="none" doc="simulation only: the true scene (name or file) the job's leaf coverage is scored against, with world_truth's world on world_day; none = not scored"/>
  <arg name="world_day" default="0" doc="simulation only: the simulated world's day of score_scene"/>
  <arg name="profile_stamps" default="none" doc="acquisition | arrival (a driver that stamps lines on receipt, keyence_experimental); none = perception.yaml's sweep_assembly.stamps"/>
  <arg name="profile_frame" default="none" doc="the profilometer frame to place lines in, for a driver that names its own (keyence_experimental: sensor_optical_frame); none = each line's frame_id"/>
  <arg name="connect_timeout_s" default="30" doc="probe_coordinator: wall seconds for the driver and the services to appear at a goal's start"/>
  <arg name="service_timeout_s" default="60" doc="probe_coordinator: wall seconds for kinect_mapper's and sweep_assembler's services to appear during a job"/>
  <arg name="coordinator" default="true" doc="false: no probe_coordinator (accuracy.launch drives the hardware itself)"/>
  <arg name="coordinator_type" default="probe_coordinator" doc="the coordinator's executable: probe_coordinator (the product) or sim_coordinator (the same with the simulation's audit, scores and world; sim.launch)"/>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node name="kinect_mapper" pkg="leaf_probe" type="kinect_mapper" required="$(arg required)" output="screen">
    <param name="config_dir" value="$(arg config_dir)"/>
  </node>
  <node name="sweep_assembler" pkg="leaf_probe" type="sweep_assembler" required="$(arg required)" output="screen">
    <param name="config_file" value="$(arg config_dir)/perception.yaml"/>
    <param name="calibration_dir" value="$(arg calibration_dir)"/>
    <param name="profile_stamps" value="$(eval '' if arg('profile_stamps') == 'none' else arg('profile_stamps'))"/>
    <param name="profile_frame" value="$(eval '' if arg('profile_frame') == 'none' else arg('profile_frame'))"/>
  </node>
  <!-- The job's roadmap: the same planner.yaml, robot.yaml and size as probe_coordinator's prepareJob (the
       coordinator checks the hash); built once if missing, then kept in the roadmap cache. -->
  <node if="$(eval hardware == 'ros' and planning == 'service')" name="prmce_planner" pkg="leaf_probe"
        type="prmce_planner" required="$(arg required)" output="screen">
    <param name="planner_config" value="$(arg config_dir)/planner.yaml"/>
    <param name="robot_config" value="$(arg config_dir)/robot.yaml"/>
    <param name="calibration_dir" value="$(arg calibration_dir)"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="build_missing_roadmap" value="true"/>
    <rosparam param="cloud_topics">[]</rosparam>
  </node>
  <node if="$(eval hardware == 'ros' and segmentation == 'service')" name="leaf_segmenter" pkg="leaf_probe"
        type="leaf_segmenter" required="$(arg required)" output="screen">
    <param name="config_file" value="$(arg config_dir)/perception.yaml"/>
  </node>
  <node if="$(arg coordinator)" name="probe_coordinator" pkg="leaf_probe" type="$(arg coordinator_type)" required="$(arg required)" output="screen">
    <param name="hardware" value="$(arg hardware)"/>
    <param name="world" value="$(arg world)"/>
    <param name="chamber" value="$(arg chamber)"/>
    <param name="config_dir" value="$(arg config_dir)"/>
    <param name="calibration_dir" value="$(eval '' if arg('calibration') == 'none' else arg('calibration'))"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="max_candidates_per_segment" value="$(arg max_candidates_per_segment)"/>
    <param name="instrument_service" value="$(eval '' if arg('instrument_service') == 'none' else arg('instrument_service'))"/>
    <param name="instrument_type" value="$(arg instrument_type)"/>
    <param name="report" value="$(arg report)"/>
    <param name="planning" value="$(arg planning)"/>
    <param name="segmentation" value="$(arg segmentation)"/>
    <param name="audit_service" value="$(eval '' if arg('audit_service') == 'none' else arg('audit_service'))"/>
    <param name="score_service" value="$(eval '' if arg('score_service') == 'none' else arg('score_service'))"/>
    <param name="world_truth" value="$(eval '' if arg('world_truth') == 'none' else arg('world_truth'))"/>
    <param name="world_encoders" value="$(arg world_encoders)"/>
    <param name="score_scene" value="$(eval '' if arg('score_scene') == 'none' else arg('score_scene'))"/>
    <param name="world_day" value="$(arg world_day)"/>
    <param name="connect_timeout_s" value="$(arg connect_timeout_s)"/>
    <param name="service_timeout_s" value="$(arg service_timeout_s)"/>
  </node>
</launch>
