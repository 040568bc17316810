<!-- The headless station core vap-station-cli on a
     running robot or simulator. Needs ROS_PACKAGE_PATH to include <build>/ros
     (package vap_station, made by the build; see package.xml beside this file):
       ROS_PACKAGE_PATH=build/ros roslaunch resources/launch/station_cli.launch
     Link settings are private parameters of the node (app/link/link_config.hpp),
     e.g. color_stale_s; topic names are relative: set ns to move them all. -->
<launch>
  <arg name="ns" default="/"/>
  <arg name="duration" default="0"/>
  <arg name="allowed_modes" default="arm_xy,arm_z,arm_roll,hold"/>
  <arg name="mapping" default="$(dirname)/../teleop/joystick.yaml"/>

  <group ns="$(arg ns)">
    <node name="vap_station" pkg="vap_station" type="vap-station-cli" output="screen" required="true"
          args="--duration $(arg duration) --allowed-modes $(arg allowed_modes) --mapping $(arg mapping)"/>
  </group>
</launch>
