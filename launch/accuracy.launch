<!-- The paper's probing-accuracy test (Figure 13, docs/probing.md) through the node suite: accuracy_runner drives
     ur_driver, kinect_mapper and sweep_assembler (RosChamberHardware, as probe_coordinator does) with the routine of
     scripts/accuracy and config/accuracy.yaml, writes accuracy.json, accuracy.txt and accuracy_fig13.png into
     out_dir, logs the table and ends the launch.
       sim:=true  (default) mock hardware as in sim.launch: the fake controller in simulated time, the simulated
                  sensors rendering `scene`, sim_auditor and sim_world. Before each orientation the runner asks
                  sim_world/place_block to put the block there (the simulated operator, with its placement error);
                  every sim node renders and scores the new block. The true probe pose comes from
                  sim_auditor/score_probe, the true face from place_block's answer: the world scores, never the
                  pipeline's belief. operator_prompt:=true also asks (as on the robot) before each orientation.
       sim:=false the real robot as in bringup.launch (robot_ip, the sensors' topics); before each orientation the
                  runner logs what the operator must do and waits for `rosservice call /accuracy_runner/continue`
                  (or /accuracy_runner/skip; prompt_timeout_s > 0 skips unanswered ones); probed, not scored: the
                  operator measures the errors, as in the paper.
     roslaunch leaf_probe accuracy.launch out_dir:=/tmp/acc orientations:=x0 repeats:=3 port_base:=24010 -->
<launch>
  <arg name="sim" default="true" doc="true: mock hardware as in sim.launch; false: the real robot as in bringup.launch"/>
  <arg name="out_dir" doc="results folder (new)"/>
  <arg name="orientations" default="x0" doc="comma-separated (x0,x+30,y-60); empty: config/accuracy.yaml"/>
  <arg name="repeats" default="0" doc="0 = config/accuracy.yaml (3)"/>
  <arg name="time_scale" default="4.0" doc="sim: simulated seconds per wall second"/>
  <arg name="port_base" default="30002" doc="sim: URScript port of the fake controller; the others follow it"/>
  <arg name="scene" default="$(find leaf_probe)/config/scenes/accuracy_block_x0.yaml"
       doc="sim: the world at start-up; its block is moved to each orientation by sim_world/place_block"/>
  <arg name="operator_prompt" default="$(eval not arg('sim'))"
       doc="ask the operator before each orientation (~continue / ~skip services); default: on the robot only"/>
  <arg name="prompt_timeout_s" default="0" doc="operator prompt: skip an orientation unanswered this long (0: wait)"/>
  <arg name="roadmap_nodes" default="0" doc="0 = config/planner.yaml"/>
  <arg name="calibration" default="$(find leaf_probe)/config/calibration" doc="calibration files the pipeline believes (tf of the sensors and the probe tip)"/>
  <arg name="config_dir" default="$(find leaf_probe)/config"
       doc="the runner's accuracy.yaml, job and planner configuration (sim: sim_world's accuracy.yaml too)"/>
  <arg name="exit_when_done" default="true" doc="false: the runner stays up after writing (tests)"/>
  <arg name="figure" default="true" doc="scripts/accuracy_figure at the end"/>
  <!-- sim:=false -->
  <arg name="robot_ip" default="none" doc="sim:=false: the UR10 controller's address"/>
  <arg name="state_interface" default="realtime" doc="sim:=false: realtime (port 30003) | rtde (30004)"/>
  <arg name="depth_topic" default="/kinect2/sd/image_depth_rect" doc="sim:=false: the Kinect's depth images (kinect2_bridge)"/>
  <arg name="info_topic" default="/kinect2/sd/camera_info" doc="sim:=false: the Kinect's camera_info"/>
  <arg name="profiles_topic" default="/profiles" doc="sim:=false: the profilometer's lines (one PointCloud2 per line)"/>
  <arg name="instrument_service" default="none" doc="sim:=false: std_srvs/Trigger called at every probing pose; none = no instrument"/>

  <!-- The sensors' topics (sim:=false: what their drivers publish; the defaults are the simulated sensors' own). -->
  <remap from="kinect2/sd/image_depth_rect" to="$(arg depth_topic)"/>
  <remap from="kinect2/sd/camera_info" to="$(arg info_topic)"/>
  <remap from="profiles" to="$(arg profiles_topic)"/>
  <param name="robot_description"
         command="$(find leaf_probe)/scripts/calibrated_urdf --urdf $(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf --calibration $(arg calibration)"/>

  <group if="$(arg sim)">
    <param name="/use_sim_time" value="true"/>
    <include file="$(find leaf_probe)/launch/sim_hardware.launch">
      <arg name="scene" value="$(arg scene)"/>
      <arg name="port_base" value="$(arg port_base)"/>
      <arg name="time_scale" value="$(arg time_scale)"/>
      <arg name="kinect_rate_hz" value="2"/>
      <arg name="accuracy_config" value="$(arg config_dir)/accuracy.yaml"/>
    </include>
    <include file="$(find leaf_probe)/launch/ur_driver.launch">
      <arg name="robot_ip" value="127.0.0.1"/>
      <arg name="urscript_port" value="$(arg port_base)"/>
      <arg name="realtime_port" value="$(eval arg('port_base') + 1)"/>
      <arg name="rtde_port" value="$(eval arg('port_base') + 2)"/>
      <arg name="dashboard_port" value="$(eval arg('port_base') - 3)"/>
    </include>
    <!-- As in sim.launch: the fake controller shares the cores; it is the clock. -->
    <param name="ur_driver/stale_after_s" value="1.0"/>
    <param name="ur_driver/clock_epoch_param" value="/fake_ur_controller/clock_epoch_s"/>
  </group>
  <group unless="$(arg sim)">
    <include file="$(find leaf_probe)/launch/ur_driver.launch">
      <arg name="robot_ip" value="$(eval '' if arg('robot_ip') == 'none' else arg('robot_ip'))"/>
      <arg name="state_interface" value="$(arg state_interface)"/>
    </include>
  </group>
  <!-- robot_state_publisher, kinect_mapper, sweep_assembler; planning and segmentation stay in the runner. -->
  <include file="$(find leaf_probe)/launch/pipeline.launch">
    <arg name="coordinator" value="false"/>
    <arg name="planning" value="in_process"/>
    <arg name="segmentation" value="in_process"/>
  </include>
  <!-- The same runner; in simulation with the simulated operator and the world's truth to score it (sim_accuracy_runner:
       /sim_world/place_block, /sim_auditor/score_probe). -->
  <node if="$(arg sim)" name="accuracy_runner" pkg="leaf_probe" type="sim_accuracy_runner"
        required="$(arg exit_when_done)" output="screen">
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="config_dir" value="$(arg config_dir)"/>
    <param name="orientations" value="$(arg orientations)"/>
    <param name="repeats" value="$(arg repeats)"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="instrument_service" value="$(eval '' if arg('instrument_service') == 'none' else arg('instrument_service'))"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="figure" value="$(arg figure)"/>
    <param name="operator_prompt" value="$(arg operator_prompt)"/>
    <param name="prompt_timeout_s" value="$(arg prompt_timeout_s)"/>
  </node>
  <node unless="$(arg sim)" name="accuracy_runner" pkg="leaf_probe" type="accuracy_runner"
        required="$(arg exit_when_done)" output="screen">
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="config_dir" value="$(arg config_dir)"/>
    <param name="orientations" value="$(arg orientations)"/>
    <param name="repeats" value="$(arg repeats)"/>
    <param name="roadmap_nodes" value="$(arg roadmap_nodes)"/>
    <param name="instrument_service" value="$(eval '' if arg('instrument_service') == 'none' else arg('instrument_service'))"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="figure" value="$(arg figure)"/>
    <param name="operator_prompt" value="$(arg operator_prompt)"/>
    <param name="prompt_timeout_s" value="$(arg prompt_timeout_s)"/>
  </node>
</launch>
