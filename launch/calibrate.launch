<!-- The guided calibration routines on the robot (docs/calibration.md): ur_driver to the UR10 and the
     calibration_routine node (~mode driver), which moves the arm through collision-checked pose sets around the
     calibration fixture of routine_config, records the sessions under out_dir, solves them and installs
     config/calibration/*.yaml only when better by their own residuals (force:=true: always). The Kinect
     (kinect2_bridge: kinect2/sd/image_ir_rect, kinect2/sd/camera_info) and the profilometer (profiles) are the
     lab's drivers; start them beside this launch, or remap the topics (ir_image, camera_info, profiles).
       roslaunch leaf_probe calibrate.launch robot_ip:=192.168.1.10 out_dir:=/data/calibration_2026_12_15
       rosservice call /calibration_routine/run_profilometer
       rosservice call /calibration_routine/run_handeye
       rosservice call /calibration_routine/record_tcp_pose    (once per taught pose, tip on the point)
       rosservice call /calibration_routine/run_tcp -->
<launch>
  <arg name="robot_ip" default="192.168.1.10" doc="the UR10 controller's address"/>
  <arg name="out_dir" doc="sessions, convergence plot and the results (required)"/>
  <arg name="routine_config" default="$(find leaf_probe)/config/calibration_routine.yaml" doc="the pose sets and the calibration fixture"/>
  <arg name="install_dir" default="$(find leaf_probe)/config/calibration" doc="where better results are installed (default: the pipeline's config/calibration)"/>
  <arg name="force" default="false" doc="true: install the results even when worse by their own residuals"/>
  <arg name="tcp_taught_file" default="none" doc="the taught TCP joint poses (record_tcp_pose); none = out_dir/tcp_taught_joints.yaml"/>
  <arg name="urscript_port" default="30002" doc="the controller's URScript port; realtime and RTDE follow it (+1, +2)"/>
  <arg name="dashboard_port" default="29999" doc="the controller's dashboard port"/>
  <arg name="world_truth" default="none" doc="simulation only: a config/sim.yaml to compare the results with; none = no comparison"/>
  <arg name="handeye_poses" default="0" doc="0 = routine_config"/>
  <arg name="lines_per_plate" default="0" doc="0 = routine_config"/>
  <arg name="time_offset_plates" default="-1" doc="plates swept there and back for the time offset; -1 = routine_config"/>
  <arg name="profile_stamps" default="acquisition" doc="acquisition (lines stamped when taken) | arrival (the profilometer driver stamps them on receipt: keyence_experimental; the sweeps are re-timed as sweep_assembler does)"/>
  <arg name="start_driver" default="true" doc="false: a ur_driver is already running"/>
  <arg name="routine_node" default="calibration_routine" doc="calibration_routine (the product) or sim_calibration_routine (the same, its results compared with world_truth; sim_calibrate.launch)"/>

  <include if="$(arg start_driver)" file="$(find leaf_probe)/launch/ur_driver.launch">
    <arg name="robot_ip" value="$(arg robot_ip)"/>
    <arg name="urscript_port" value="$(arg urscript_port)"/>
    <arg name="realtime_port" value="$(eval arg('urscript_port') + 1)"/>
    <arg name="rtde_port" value="$(eval arg('urscript_port') + 2)"/>
    <arg name="dashboard_port" value="$(arg dashboard_port)"/>
  </include>
  <node name="calibration_routine" pkg="leaf_probe" type="$(arg routine_node)" output="screen" required="true">
    <param name="mode" value="driver"/>
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="routine_config" value="$(arg routine_config)"/>
    <param name="install_dir" value="$(arg install_dir)"/>
    <param name="force" value="$(arg force)"/>
    <param name="tcp_taught_file" value="$(eval '' if arg('tcp_taught_file') == 'none' else arg('tcp_taught_file'))"/>
    <param name="world_truth" value="$(eval '' if arg('world_truth') == 'none' else arg('world_truth'))"/>
    <param name="handeye_poses" value="$(arg handeye_poses)"/>
    <param name="lines_per_plate" value="$(arg lines_per_plate)"/>
    <param name="time_offset_plates" value="$(arg time_offset_plates)"/>
    <param name="profile_stamps" value="$(arg profile_stamps)"/>
    <param name="execute_action" value="execute_path"/>
  </node>
</launch>
