<launch>
  <!-- ur_driver alone (docs/driver.md). The lab: roslaunch leaf_probe ur_driver.launch robot_ip:=192.168.1.10
       The fake controller: roslaunch leaf_probe ur_driver.launch fake:=true -->
  <arg name="robot_ip" default="127.0.0.1" doc="the UR10 controller's address"/>
  <arg name="state_interface" default="realtime" doc="realtime (port 30003) | rtde (30004)"/>  <!-- realtime (30003) | rtde (30004) -->
  <arg name="urscript_port" default="30002" doc="the controller's URScript port"/>
  <arg name="realtime_port" default="30003" doc="the controller's real-time state port"/>
  <arg name="rtde_port" default="30004" doc="the controller's RTDE port"/>
  <arg name="dashboard_port" default="29999" doc="the controller's dashboard port"/>
  <arg name="config" default="$(find leaf_probe)/config/ur_driver.yaml" doc="the driver's configuration"/>
  <arg name="fake" default="false" doc="true: also start fake_ur_controller on 127.0.0.1 at the same ports"/>  <!-- also start fake_ur_controller on 127.0.0.1 at the same ports -->
  <node if="$(arg fake)" name="fake_ur_controller" pkg="leaf_probe" type="fake_ur_controller" required="true">
    <param name="port_base" value="$(arg urscript_port)"/>
  </node>
  <node name="ur_driver" pkg="leaf_probe" type="ur_driver" required="true" output="screen">
    <param name="config" value="$(arg config)"/>
    <param name="robot_ip" value="$(arg robot_ip)"/>
    <param name="state_interface" value="$(arg state_interface)"/>
    <param name="urscript_port" value="$(arg urscript_port)"/>
    <param name="realtime_port" value="$(arg realtime_port)"/>
    <param name="rtde_port" value="$(arg rtde_port)"/>
    <param name="dashboard_port" value="$(arg dashboard_port)"/>
  </node>
</launch>
