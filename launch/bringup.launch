<!-- The probing job on the real robot (README "Running on the UR10"): ur_driver to the UR10 controller at robot_ip,
     the pipeline nodes (robot_state_publisher with the calibrated URDF, kinect_mapper, sweep_assembler,
     prmce_planner, leaf_segmenter, probe_coordinator over ROS) and the sensors' topics remapped to what their drivers publish:
       - Kinect V2 through iai_kinect2's kinect2_bridge (started separately): depth_topic (16UC1, mm) and info_topic;
       - the profilometer's driver: profiles_topic (sensor_msgs/PointCloud2, one line per message, stamped at
         acquisition, frame profilometer_optical_frame);
       - the instrument: instrument_service (std_srvs/Trigger at every probing pose), empty = none.
     Then start a job with scripts/run_job RESULTS_DIR. -->
<launch>
  <arg name="robot_ip" doc="the UR10 controller's address"/>
  <arg name="state_interface" default="realtime" doc="realtime (30003) | rtde (30004)"/>
  <arg name="depth_topic" default="/kinect2/sd/image_depth_rect" doc="the Kinect's depth images (kinect2_bridge)"/>
  <arg name="info_topic" default="/kinect2/sd/camera_info" doc="the Kinect's camera_info"/>
  <arg name="profiles_topic" default="/profiles" doc="the profilometer's lines (one PointCloud2 per line, frame profilometer_optical_frame)"/>
  <arg name="profile_stamps" default="none" doc="acquisition (lines stamped when taken) | arrival (the driver stamps them on receipt: keyence_experimental; docs/driver.md); none = perception.yaml's sweep_assembly.stamps (acquisition)"/>
  <arg name="profile_frame" default="none" doc="the URDF frame the profiles are in, for a driver that names its own frame (keyence_experimental: sensor_optical_frame -> profilometer_optical_frame); none = each line's frame_id"/>
  <arg name="instrument_service" default="none" doc="std_srvs/Trigger called at every probing pose after the dwell; none = no instrument"/>
  <arg name="calibration" default="$(find leaf_probe)/config/calibration" doc="calibration files the pipeline believes (tf of the sensors and the probe tip); empty: the URDF's CAD values"/>
  <arg name="rviz" default="false" doc="true: also start rviz with config/rviz/leaf_probe.rviz"/>

  <param name="robot_description"
         command="$(find leaf_probe)/scripts/calibrated_urdf --urdf $(find leaf_probe)/config/urdf/ur10_leaf_probe.urdf --calibration $(arg calibration)"/>
  <include file="$(find leaf_probe)/launch/ur_driver.launch">
    <arg name="robot_ip" value="$(arg robot_ip)"/>
    <arg name="state_interface" value="$(arg state_interface)"/>
  </include>
  <remap from="kinect2/sd/image_depth_rect" to="$(arg depth_topic)"/>
  <remap from="kinect2/sd/camera_info" to="$(arg info_topic)"/>
  <remap from="profiles" to="$(arg profiles_topic)"/>
  <include file="$(find leaf_probe)/launch/pipeline.launch">
    <arg name="hardware" value="ros"/>
    <arg name="world" value="robot $(arg robot_ip)"/>
    <arg name="instrument_service" value="$(arg instrument_service)"/>
    <arg name="profile_stamps" value="$(arg profile_stamps)"/>
    <arg name="calibration" value="$(eval 'cad' if arg('calibration') == '' else arg('calibration'))"/>
    <arg name="profile_frame" value="$(arg profile_frame)"/>
  </include>
  <node if="$(arg rviz)" name="rviz" pkg="leaf_probe" type="leaf_probe_rviz" args="-d $(find leaf_probe)/config/rviz/leaf_probe.rviz">
    <!-- Debian has no media_export, which rviz asks rospack for at start: config/rviz/packages has a stand-in. -->
    <env name="ROS_PACKAGE_PATH" value="$(find leaf_probe)/config/rviz/packages:$(optenv ROS_PACKAGE_PATH)"/>
  </node>
</launch>
