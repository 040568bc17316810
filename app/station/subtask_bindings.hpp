// What the station does for each subtask behaviour of a task file (the
// `behavior:` key of docs/task-files.md's subtasks): the manual
// module's allowed control modes and prompt, and the autonomous module's goal
// for the pick behaviour. The five bin-picking behaviours of thesis §6.1 are
// bound; any other name (or none) runs as an operator-reported module: the
// manual module with every arm mode, the autonomous one with no robot
// behaviour (the operator reports its outcome; the prompt says so).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "behaviors/pick_behavior.hpp"
#include "planner/task.hpp"
#include "teleop/modes.hpp"

namespace vap::app {

struct SubtaskBinding {
  std::string behavior;  // as in the task file; "" when none
  bool known = false;    // one of the five bin-picking behaviours
  std::vector<teleop::ControlMode> manual_modes;
  bool manual_click_selects = false;  // the operator selects by clicking the HUD
  std::string manual_prompt;
  std::optional<behaviors::PickGoal> goal;  // the autonomous module's goal
  std::string autonomous_prompt;
};

SubtaskBinding binding_for(const std::string& behavior);

// Subtask id -> behaviour name, over the task file's `behavior:` keys.
using BehaviorOverrides = std::map<std::string, std::string>;
// Throws std::invalid_argument naming the override when its subtask is not in
// the task or its behaviour is not one of the five.
void validate_behavior_overrides(const planner::Task& task, const BehaviorOverrides& overrides);

}  // namespace vap::app
