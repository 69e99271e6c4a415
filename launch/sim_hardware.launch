<!-- The simulated hardware of the chamber, for sim.launch to include: the fake UR controller on the real
     controller's ports (reporting the joints with the world's encoder offsets and noise; its ~joint_states are the
     true joints), the Kinect V2 and the profilometer rendered from a scene at the TRUE poses: the fake
     controller's joint states and the world's mounts (config/sim.yaml, world); pose_source:=tf renders at the poses
     tf gives instead (the driver + robot_state_publisher + the calibrated URDF: the pipeline's belief). The scene's ground truth is written to
     $(arg ground_truth_prefix)_{leaves,scene}.ply and _labels.yaml when the prefix is set. sim_auditor audits the
     arm's true motion (the fake controller's joint states) against the true scene and scores probes (docs/sim.md):
     services sim_auditor/report and sim_auditor/score_probe. sim_world is the one authority over the world's blocks:
     sim_world/place_block moves a block (the simulated operator; the accuracy test's runner calls it) and the three
     sim nodes follow its latched /sim_world/blocks before the call returns (docs/sim.md "Moving a block"). -->
<launch>
  <arg name="scene" default="mockup_four_plants" doc="the simulated chamber: a config/scenes name or file"/>
  <arg name="ground_truth_prefix" default="none" doc="write the true leaves and scene as PREFIX_{leaves,scene}.ply and PREFIX_labels.yaml; none = not written"/>
  <arg name="port_base" default="30002" doc="TCP ports of the fake UR controller: URScript port_base, realtime +1, RTDE +2, dashboard -3"/>
  <arg name="kinect_rate_hz" default="15" doc="frames per second of the simulated Kinect"/>
  <arg name="time_scale" default="1.0" doc="simulated seconds per wall second (with /use_sim_time: /clock)"/>
  <arg name="pose_source" default="truth" doc="truth | tf"/>
  <arg name="fixture" default="none" doc="a config/calibration_routine.yaml whose calibration fixture is put into the world; none = no fixture"/>
  <arg name="audit" default="true" doc="sim_auditor (needs leaves in the scene to score probes against)"/>
  <arg name="world" default="$(find leaf_probe)/config/sim.yaml"
       doc="the world whose encoder offsets and noise the fake controller reports with"/>
  <arg name="accuracy_config" default="$(find leaf_probe)/config/accuracy.yaml"
       doc="sim_world: the accuracy test's nominal faces and the operator's placement error"/>
  <arg name="encoders" default="true" doc="false: the fake controller reports the true joints (exact encoders)"/>
  <arg name="day" default="0" doc="the simulated world's day: plants that many days older, pots turned and moved"/>
  <arg name="driver_style" default="sensor" doc="how sim_profilometer publishes: sensor (lines stamped when taken) | keyence_experimental (as that ROS driver: every other line, PCL layout, its own frame, stamped on arrival 8 +- 3 ms late)"/>
  <arg name="controller_required" default="true" doc="false: the fake controller may die without ending the launch (a robot's power loss, fault tests)"/>
  <arg name="clock_rate_hz" default="25" doc="/clock messages per simulated second (0 = every control tick, 125 Hz); every node receives each one"/>
  <node name="fake_ur_controller" pkg="leaf_probe" type="fake_ur_controller" required="$(arg controller_required)">
    <param name="port_base" value="$(arg port_base)"/>
    <param name="clock_rate_hz" value="$(arg clock_rate_hz)"/>
    <param if="$(arg encoders)" name="world" value="$(arg world)"/>
    <param name="time_scale" value="$(arg time_scale)"/>
  </node>
  <node name="sim_kinect" pkg="leaf_probe" type="sim_kinect" required="true">
    <param name="day" value="$(arg day)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="rate_hz" value="$(arg kinect_rate_hz)"/>
    <param name="pose_source" value="$(arg pose_source)"/>
    <param name="ground_truth_prefix" value="$(eval '' if arg('ground_truth_prefix') == 'none' else arg('ground_truth_prefix'))"/>
    <param name="fixture" value="$(eval '' if arg('fixture') == 'none' else arg('fixture'))"/>
  </node>
  <!-- Scores, never feeds the pipeline: the contact audit of the arm's true motion and the true probing error. -->
  <node if="$(arg audit)" name="sim_auditor" pkg="leaf_probe" type="sim_auditor" required="true">
    <param name="day" value="$(arg day)"/>
    <param name="scene" value="$(arg scene)"/>
  </node>
  <!-- The simulated instrument: a leaf spectrometer reading the TRUE leaf under the TRUE tip (service
       sim_instrument/measure, leaf_probe/Measure). -->
  <node if="$(arg audit)" name="sim_instrument" pkg="leaf_probe" type="sim_instrument" required="true">
    <param name="day" value="$(arg day)"/>
    <param name="scene" value="$(arg scene)"/>
  </node>
  <!-- Where the blocks stand (one authority; the sensors and the auditor follow it). Never read by the pipeline. -->
  <node name="sim_world" pkg="leaf_probe" type="sim_world" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="accuracy_config" value="$(arg accuracy_config)"/>
    <param name="followers" value="$(eval 'sim_kinect,sim_profilometer' + (',sim_auditor' if audit else ''))"/>
  </node>
  <node name="sim_profilometer" pkg="leaf_probe" type="sim_profilometer" required="true">
    <param name="day" value="$(arg day)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="pose_source" value="$(arg pose_source)"/>
    <param name="fixture" value="$(eval '' if arg('fixture') == 'none' else arg('fixture'))"/>
    <param name="driver_style" value="$(arg driver_style)"/>
  </node>
</launch>
