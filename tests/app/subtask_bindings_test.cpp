// Subtask bindings: what the station does for each
// behaviour name of a task file.
#include "station/subtask_bindings.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>

#include "planner/task_loader.hpp"

namespace {

using vap::app::binding_for;
using vap::behaviors::PickGoal;
using vap::teleop::ControlMode;

bool allows(const vap::app::SubtaskBinding& b, ControlMode m) {
  return std::find(b.manual_modes.begin(), b.manual_modes.end(), m) != b.manual_modes.end();
}

}  // namespace

TEST(SubtaskBindings, TheFiveBinPickingBehavioursHaveTheirGoalAndModes) {
  struct Case {
    const char* name;
    PickGoal goal;
    ControlMode mode;
  };
  for (const Case& c : {Case{"object_selection", PickGoal::kSelect, ControlMode::kHold},
                        Case{"xy_positioning", PickGoal::kCentre, ControlMode::kArmXY},
                        Case{"yaw_rotation", PickGoal::kAlign, ControlMode::kArmRoll},
                        Case{"height", PickGoal::kDescend, ControlMode::kArmZ},
                        Case{"grasp_lift", PickGoal::kGraspLift, ControlMode::kArmZ}}) {
    const vap::app::SubtaskBinding b = binding_for(c.name);
    EXPECT_TRUE(b.known) << c.name;
    ASSERT_TRUE(b.goal) << c.name;
    EXPECT_EQ(*b.goal, c.goal) << c.name;
    EXPECT_TRUE(allows(b, c.mode)) << c.name;
    EXPECT_FALSE(b.manual_prompt.empty()) << c.name;
    EXPECT_FALSE(b.autonomous_prompt.empty()) << c.name;
  }
  EXPECT_TRUE(binding_for("object_selection").manual_click_selects);
  EXPECT_FALSE(allows(binding_for("height"), ControlMode::kArmXY));  // only the subtask's own axes
  EXPECT_TRUE(allows(binding_for("yaw_rotation"), ControlMode::kYawSelect));
}

TEST(SubtaskBindings, UnknownOrMissingBehavioursAreOperatorReported) {
  for (const char* name : {"", "open_door"}) {
    const vap::app::SubtaskBinding b = binding_for(name);
    EXPECT_FALSE(b.known) << name;
    EXPECT_FALSE(b.goal) << name;
    EXPECT_TRUE(allows(b, ControlMode::kArmXY) && allows(b, ControlMode::kArmZ)) << name;
    EXPECT_NE(b.autonomous_prompt.find("report"), std::string::npos) << name;
  }
  EXPECT_NE(binding_for("open_door").autonomous_prompt.find("open_door"), std::string::npos);
}

TEST(SubtaskBindings, OverridesAreCheckedAgainstTheTask) {
  const vap::planner::Task task =
      vap::planner::load_task_file(VAP_RESOURCES_DIR "/tasks/bin-picking-uncluttered-trial2.yaml");
  EXPECT_NO_THROW(vap::app::validate_behavior_overrides(task, {{"xy", "height"}, {"grasp", "grasp_lift"}}));
  try {
    vap::app::validate_behavior_overrides(task, {{"nosuch", "height"}});
    ADD_FAILURE() << "an unknown subtask was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no subtask 'nosuch'"), std::string::npos) << e.what();
  }
  try {
    vap::app::validate_behavior_overrides(task, {{"xy", "fly"}});
    ADD_FAILURE() << "an unknown behaviour was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown behaviour"), std::string::npos) << e.what();
  }
}
