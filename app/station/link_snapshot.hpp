// The trial runner's per-tick reading of the robot link (LinkSnapshot) from
// the link's status: what the station's controller and vap-study's ROS rig
// both hand to TrialRunner::tick.
#pragma once

#include "core/robot_link.hpp"
#include "station/trial_runner.hpp"

namespace vap::app {

inline LinkSnapshot link_snapshot(const LinkStatus& link) {
  LinkSnapshot s;
  s.link_up = link.link_up;
  s.camera = link.camera;
  s.robot_faults = link.robot.faults;
  s.last_fault = link.robot.last_fault;
  if (link.robot.have_pose) {
    s.robot_roll = link.robot.roll;
    s.arm_pose = behaviors::ArmPoseSample{link.robot.x, link.robot.y, link.robot.z, link.robot.roll};
  }
  return s;
}

}  // namespace vap::app
