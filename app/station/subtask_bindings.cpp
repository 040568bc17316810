#include "station/subtask_bindings.hpp"

#include <stdexcept>

namespace vap::app {

SubtaskBinding binding_for(const std::string& behavior) {
  using teleop::ControlMode;
  SubtaskBinding b;
  b.behavior = behavior;
  b.goal = behaviors::goal_for_behavior(behavior);
  b.known = b.goal.has_value();
  // Each manual module starts on hold (the stick moves nothing until the
  // operator picks the mode: teleop's ModeCycler), hence "mode button".
  const std::string confirm = ", then pull the trigger (or press S)";
  if (behavior == "object_selection") {
    b.manual_modes = {ControlMode::kHold};
    b.manual_click_selects = true;
    b.manual_prompt = "Click the object to pick on the camera view" + confirm;
    b.autonomous_prompt = "Robot: selecting the object nearest the centre of the view";
  } else if (behavior == "xy_positioning") {
    b.manual_modes = {ControlMode::kArmXY};
    b.manual_prompt = "Mode button to ARM XY, move the gripper over the object" + confirm;
    b.autonomous_prompt = "Robot: centring over the object";
  } else if (behavior == "yaw_rotation") {
    b.manual_modes = {ControlMode::kArmRoll, ControlMode::kYawSelect};
    // YAW SELECT is the gesture of thesis fig. 2.7: the twist turns a line on
    // the HUD, the trigger turns the gripper to it (TrialRunner).
    b.manual_prompt =
        "Mode button to ARM ROLL and twist the stick to turn the gripper across the object" + confirm +
        "; or mode button to YAW SELECT, twist to lay the line across the object, trigger: the robot turns to it";
    b.autonomous_prompt = "Robot: aligning the fingers across the object";
  } else if (behavior == "height") {
    b.manual_modes = {ControlMode::kArmZ};
    b.manual_prompt = "Mode button to ARM Z, lower the gripper to the object's grasp height" + confirm;
    b.autonomous_prompt = "Robot: lowering to the grasp height";
  } else if (behavior == "grasp_lift") {
    b.manual_modes = {ControlMode::kArmZ};
    b.manual_prompt = "Gripper button to close, mode button to ARM Z, lift the object" + confirm;
    b.autonomous_prompt = "Robot: grasping and lifting";
  } else {
    b.manual_modes = {ControlMode::kArmXY, ControlMode::kArmZ, ControlMode::kArmRoll, ControlMode::kHold};
    b.manual_prompt = "Do this subtask with the joystick (mode button cycles the modes)" + confirm;
    b.autonomous_prompt = behavior.empty()
                              ? "No robot behaviour is bound to this subtask: report its outcome (S, E or F)"
                              : "Unknown behaviour '" + behavior + "': report the outcome (S, E or F)";
  }
  return b;
}

void validate_behavior_overrides(const planner::Task& task, const BehaviorOverrides& overrides) {
  for (const auto& [subtask, behavior] : overrides) {
    if (task.subtask_index(subtask) < 0) {
      throw std::invalid_argument("--behavior " + subtask + "=" + behavior + ": the task has no subtask '" + subtask +
                                  "'");
    }
    if (!behaviors::goal_for_behavior(behavior)) {
      throw std::invalid_argument("--behavior " + subtask + "=" + behavior +
                                  ": unknown behaviour (known: object_selection, xy_positioning, yaw_rotation, "
                                  "height, grasp_lift)");
    }
  }
}

}  // namespace vap::app
