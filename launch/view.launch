<!-- Robot model in rviz: URDF + robot_state_publisher + a joint_states source (joint_state_source, or a real
     driver when joint_source:=none). Publish a leaf_probe/JointConfiguration on /joint_state_source/command to
     look at any configuration, e.g. a probing goal. -->
<launch>
  <arg name="rviz" default="true" doc="false: no rviz (robot_state_publisher and the joint source only)"/>
  <arg name="joint_source" default="joint_state_source" doc="joint_state_source | none"/>
  <arg name="positions" default="[0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]" doc="joint_state_source: the joint positions shown at start (rad)"/>

  <arg name="calibration" default="$(find leaf_probe)/config/calibration"
       doc="calibration files for the sensor and probe-tip joints (tf then carries them); empty: the URDF's CAD values"/>
  <param if="$(eval calibration == '')" name="robot_description"
         textfile="$(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf"/>
  <param unless="$(eval calibration == '')" name="robot_description"
         command="$(find leaf_probe)/scripts/calibrated_urdf --urdf $(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf --calibration $(arg calibration)"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node if="$(eval joint_source == 'joint_state_source')" name="joint_state_source" pkg="leaf_probe"
        type="joint_state_source">
    <rosparam param="positions" subst_value="true">$(arg positions)</rosparam>
  </node>
  <node if="$(arg rviz)" name="rviz" pkg="leaf_probe" type="leaf_probe_rviz" args="-d $(find leaf_probe)/config/rviz/leaf_probe.rviz">
    <!-- Debian has no media_export, which rviz asks rospack for at start: config/rviz/packages has a stand-in. -->
    <env name="ROS_PACKAGE_PATH" value="$(find leaf_probe)/config/rviz/packages:$(optenv ROS_PACKAGE_PATH)"/>
  </node>
</launch>
