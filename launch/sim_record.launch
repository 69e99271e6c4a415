<!-- Records a short simulated run without an arm: Kinect frames from a fixed camera above the mock-up and
     profiler lines from a scanner sweeping over plant 1 at 0.1 m/s (the paper's scan speed). Ends by itself.
     roslaunch leaf_probe sim_record.launch bag:=$PWD/test/data/sim_mockup.bag -->
<launch>
  <arg name="bag" default="$(find leaf_probe)/test/data/sim_mockup.bag" doc="the bag written"/>
  <arg name="scene" default="mockup_four_plants" doc="the simulated chamber: a config/scenes name or file"/>
  <arg name="duration" default="0.8" doc="seconds recorded"/>
  <!-- messages per topic: keeps the bag under 2 MB (400 lines = 20 mm of sweep) -->
  <arg name="limit" default="400" doc="messages per topic: keeps the bag under 2 MB (400 lines = 20 mm of sweep)"/>
  <node name="sim_kinect" pkg="leaf_probe" type="sim_kinect" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="rate_hz" value="10"/>
    <!-- 0.8 m above the canopy, looking straight down (roll = pi) -->
    <rosparam param="fixed_pose">[0.85, 0.0, 0.73, 3.141593, 0.0, 0.0]</rosparam>
  </node>
  <node name="sim_profilometer" pkg="leaf_probe" type="sim_profilometer" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="always_render" value="true"/>
    <!-- 0.3 m above the canopy of plant 1 (y = -0.15), line along base y, sweeping along base +x -->
    <rosparam param="fixed_pose">[0.80, -0.15, 0.23, 3.141593, 0.0, 1.570796]</rosparam>
    <rosparam param="sweep_velocity_m_s">[0.1, 0.0, 0.0]</rosparam>
    <param name="sweep_length_m" value="0.1"/>
  </node>
  <!-- started once the simulators publish (they build the scene first) -->
  <node name="record" pkg="rosbag" type="record" required="true" launch-prefix="bash -c 'sleep 4; $0 $@'"
        args="--bz2 -O $(arg bag) --duration=$(arg duration) --limit=$(arg limit) /kinect2/sd/image_depth_rect /kinect2/sd/camera_info /profiles /tf /tf_static"/>
</launch>
