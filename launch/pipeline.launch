<!-- The pipeline nodes of a probing job, shared by sim.launch (mock hardware) and bringup.launch (the real robot):
     robot_state_publisher on the driver's joint_states, kinect_mapper, sweep_assembler and probe_coordinator (which
     plans with PRMCE itself). The driver and the sensors come from the including file. -->
<launch>
  <arg name="hardware" default="ros"/>
  <arg name="world" default="robot"/>
  <arg name="roadmap_nodes" default="0"/>
  <arg name="max_candidates_per_segment" default="0"/>
  <arg name="instrument_service" default="" doc="std_srvs/Trigger called at every probing pose; empty = none"/>
  <arg name="config_dir" default="$(find leaf_probe)/config"/>
  <arg name="report" default="true"/>
  <arg name="required" default="true" doc="the launch ends when a pipeline node dies (false: fault tests)"/>
  <arg name="audit_service" default="" doc="simulation only: sim_auditor's report service; empty = no audit"/>
  <arg name="score_service" default="" doc="simulation only: sim_auditor's score_probe service; empty = none"/>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node name="kinect_mapper" pkg="leaf_probe" type="kinect_mapper" required="$(arg required)" output="screen">
    <param name="config_dir" value="$(arg config_dir)"/>
  </node>
  <node name="sweep_assembler" pkg="leaf_probe" type="sweep_assembler" required="$(arg required)" output="screen">
    <param name="config_file" value="$(arg config_dir)/perception.yaml"/>
  </node>
  <node name="probe_coordinator" pkg="leaf_probe" type="probe_coordinator" required="$(arg required)" output="screen">
    <param name="hardware" value="$(arg hardware)"/>
    <param name="world" value="$(arg world)"/>
    <param name="config_dir" value="$(arg config_dir)"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="max_candidates_per_segment" value="$(arg max_candidates_per_segment)"/>
    <param name="instrument_service" value="$(arg instrument_service)"/>
    <param name="report" value="$(arg report)"/>
    <param name="audit_service" value="$(arg audit_service)"/>
    <param name="score_service" value="$(arg score_service)"/>
  </node>
</launch>
