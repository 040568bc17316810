// The ROS interface between the station and the robot: one place for the
// default names, relative so that a namespace or remapping moves them all.
// The simulated robot serves exactly these, so the station cannot tell it
// from the real one. Plain strings: no ROS header here.
#pragma once

#include <string>

namespace vap::app {

struct Topics {
  // Robot -> station.
  std::string color_image = "camera/color/image_raw";    // sensor_msgs/Image, bgr8 or rgb8
  std::string depth_image = "camera/depth/image_raw";    // sensor_msgs/Image, 16UC1 mm or 32FC1 m, aligned to colour
  std::string camera_info = "camera/color/camera_info";  // sensor_msgs/CameraInfo
  std::string arm_pose = "arm/pose";  // geometry_msgs/PoseStamped, end effector (x, y, z, roll) in the table frame
  std::string gripper_state = "gripper/state";  // std_msgs/Bool, true = closed
  std::string held_object = "gripper/held";     // std_msgs/Int32, object id held, -1 = none
  std::string faults = "robot/faults";          // diagnostic_msgs/DiagnosticArray (collisions, limits)
  // Station -> robot.
  std::string arm_cmd_vel = "arm/cmd_vel";          // geometry_msgs/Twist, camera frame (teleop/command.hpp)
  std::string base_cmd_vel = "base/cmd_vel";        // geometry_msgs/Twist, base frame (REP 103)
  std::string gripper_command = "gripper/command";  // std_msgs/Bool, true = close
  std::string station_state = "station/state";      // std_msgs/String, JSON: node, module, level, e-stop
  std::string estop_state = "station/estop_state";  // std_msgs/Bool, latched: the e-stop is engaged
  std::string diagnostics = "/diagnostics";         // diagnostic_msgs/DiagnosticArray: link, camera, joystick
  // Anyone -> station.
  std::string estop = "station/estop";  // std_msgs/Bool: true engages the e-stop; false does nothing
  // Simulator services.
  // std_srvs/Trigger: a new scene (seed = ~next_scene_seed when set, else ~seed parameter + count)
  std::string reset_service = "sim/reset";
  // std_srvs/Trigger: the reset move after a hard fault (gripper open, arm to the imaging pose)
  std::string home_arm_service = "sim/home_arm";
};

}  // namespace vap::app
