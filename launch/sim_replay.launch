<!-- Replays a recorded simulated run (Kinect frames, profiler lines, tf) in a loop, in place of sim_kinect and
     sim_profilometer: roslaunch leaf_probe sim_replay.launch [bag:=...] -->
<launch>
  <arg name="bag" default="$(find leaf_probe)/test/data/sim_mockup.bag" doc="the bag replayed in a loop"/>
  <node name="sim_replay" pkg="rosbag" type="play" required="true" args="--loop --quiet $(arg bag)"/>
</launch>
