<?xml version="1.0"?>
<!-- A ROS package manifest for roslaunch only: roslaunch finds a node's
     executable inside a ROS package, so the build copies this file to
     <build>/ros/vap_station/ and links the node executables beside it.
     Point ROS_PACKAGE_PATH at <build>/ros to use the launch files here. -->
<package format="2">
  <name>vap_station</name>
  <version>0.1.0</version>
  <description>VAP station executables for roslaunch (built by CMake, not catkin).</description>
  <maintainer email="vap@example.invalid">VAP station</maintainer>
  <license>Proprietary</license>
</package>
