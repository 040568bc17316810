<!-- The simulated robot vap-sim-robot.
     Needs ROS_PACKAGE_PATH to include <build>/ros (package vap_station, made by
     the build; see package.xml beside this file). Example:
       ROS_PACKAGE_PATH=build/ros roslaunch resources/launch/sim_robot.launch seed:=7 cluttered:=true
     A scene profile (resources/sim/scene-profiles.yaml, docs/simulator.md):
       ... sim_robot.launch profile:=cluttered
     Simulated time, twice real time (the node publishes /clock):
       ... sim_robot.launch use_sim_time:=true real_time_factor:=2.0
     Topic names are relative: set ns to move them all. -->
<launch>
  <arg name="ns" default="/"/>
  <arg name="seed" default="1"/>
  <!-- Empty: the profile's value (without a profile: false and true). -->
  <arg name="cluttered" default=""/>
  <arg name="camera_noise" default=""/>
  <arg name="rate_hz" default="30.0"/>
  <arg name="physics_hz" default="100.0"/>
  <arg name="command_timeout_s" default="0.5"/>
  <arg name="use_sim_time" default="false"/>
  <arg name="real_time_factor" default="1.0"/>
  <!-- Empty: no profile (the ideal simulator); profiles_file empty: the bundled file. -->
  <arg name="profile" default=""/>
  <arg name="profiles_file" default=""/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <group ns="$(arg ns)">
    <node name="vap_sim_robot" pkg="vap_station" type="vap-sim-robot" output="screen" required="true">
      <param name="seed" value="$(arg seed)"/>
      <param if="$(eval cluttered != '')" name="cluttered" value="$(arg cluttered)"/>
      <param if="$(eval camera_noise != '')" name="camera_noise" value="$(arg camera_noise)"/>
      <param name="rate_hz" value="$(arg rate_hz)"/>
      <param name="physics_hz" value="$(arg physics_hz)"/>
      <param name="command_timeout_s" value="$(arg command_timeout_s)"/>
      <param name="real_time_factor" value="$(arg real_time_factor)"/>
      <param if="$(eval profile != '')" name="profile" type="str" value="$(arg profile)"/>
      <param if="$(eval profiles_file != '')" name="profiles_file" type="str" value="$(arg profiles_file)"/>
    </node>
  </group>
</launch>
