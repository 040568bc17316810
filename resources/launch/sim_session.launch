<!-- The simulated robot and the headless station together (what scripts/run
     starts, for those who prefer roslaunch):
       ROS_PACKAGE_PATH=build/ros roslaunch resources/launch/sim_session.launch seed:=3 cluttered:=true
     The simulator goes on the master ROS_MASTER_URI names (roslaunch starts a
     roscore there when none answers): next to a real robot, whose master that
     may be, launch station_cli.launch alone. -->
<launch>
  <arg name="seed" default="1"/>
  <arg name="cluttered" default="false"/>
  <arg name="duration" default="0"/>
  <include file="$(dirname)/sim_robot.launch">
    <arg name="seed" value="$(arg seed)"/>
    <arg name="cluttered" value="$(arg cluttered)"/>
  </include>
  <include file="$(dirname)/station_cli.launch">
    <arg name="duration" value="$(arg duration)"/>
  </include>
</launch>
