<?xml version="1.0"?>
<!-- A stand-in for ROS's media_export, which Debian does not package although its rviz depends on it: at every
     start rviz asks rospack (plugins, attribute ogre_media_path, of media_export) for extra Ogre media folders, and
     without a media_export package rospack prints "[rospack] Error: no such package media_export". This empty
     package answers that query (no package exports media); the launch files that start rviz put its folder,
     config/rviz/packages, on the rviz node's ROS_PACKAGE_PATH. Not built, not installed. -->
<package format="2">
  <name>media_export</name>
  <version>0.0.0</version>
  <description>Empty stand-in for media_export (rviz's Ogre media path query), for Debian's rviz.</description>
  <maintainer email="leaf_probe@example.com">leaf_probe</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
