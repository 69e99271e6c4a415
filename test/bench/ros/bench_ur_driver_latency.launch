<launch>
  <!-- State-to-joint_states latency of ur_driver (docs/driver.md). The bench node hosts the fake controller on
       31399/31402..31404 and writes JSON to $(arg output). -->
  <arg name="output" default="/tmp/bench_ur_driver_latency.json"/>
  <arg name="duration_s" default="20"/>
  <node name="ur_driver" pkg="leaf_probe" type="ur_driver">
    <param name="urscript_port" value="31402"/>
    <param name="realtime_port" value="31403"/>
    <param name="rtde_port" value="31404"/>
    <param name="dashboard_port" value="31399"/>
  </node>
  <node name="bench" pkg="leaf_probe" type="bench_ur_driver_latency" required="true" output="screen">
    <param name="port_base" value="31402"/>
    <param name="duration_s" value="$(arg duration_s)"/>
    <param name="output" value="$(arg output)"/>
  </node>
</launch>
