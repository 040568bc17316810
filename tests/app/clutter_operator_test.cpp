// Scenes of the cluttered bin-picking study (resources/studies/
// bin-picking-cluttered.yaml, seed 1) as they were generated with towers
// (scene_replay.hpp: cluttered_protocol_with_towers), replayed in the lockstep
// rig: the simulated operator's manual trials that failed the same way at
// every restart until the 240 s limit.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "planner/task.hpp"
#include "scene_replay.hpp"
#include "study/study.hpp"

namespace vap::study {
namespace {

const Protocol& cluttered() { return cluttered_protocol_with_towers(); }

int notes_with(const SceneRun& run, const std::string& text) {
  int n = 0;
  for (const std::string& note : run.notes) n += note.find(text) != std::string::npos ? 1 : 0;
  return n;
}

// Calibration subject s01's first all-manual trial (scene derive_seed(1, 1,
// 0, 0), xy by hand before the selection): the height collided with object
// 7, a neighbour of the object chosen (top at 1.66 cm); after the restart the
// yaw's target box flicked between the object (grasp line at 163 deg) and a
// neighbour 77 px away (at 38 deg), the operator steered by whichever it
// showed, turned back and forth, gave up after 33 s and pressed E, six times
// in a row until the limit. It now follows its own object, and after the
// collision it picks another one.
TEST(ClutterOperator, CalibrationS01Trial1YawAfterTheCollisionDoesNotLoop) {
  const SceneRun run = study_trial(cluttered(), 1, 0, manual_calibration_spec(cluttered(), 0, 0), 240.0);
  EXPECT_LE(most_soft_errors_in_a_row(run, "yaw"), 2);
  EXPECT_LE(notes_with(run, "collision with object 7 "), 1);  // the same approach is not repeated
}

// Calibration subject s01's second and third all-manual trials (scenes
// derive_seed(1, 1, 0, 2) and (1, 1, 0, 4), xy by hand before the selection
// in both): in the xy module the operator centred object 2, a sheet of paper
// (flat clutter; it took the object nearest the centre, not the one it would
// select), selected it, and the grasp failed on it at every restart ("is
// flat clutter, not graspable": 4 times in the study's trial 2, 13 times in
// trial 3, until the 240 s limit; one every 20 s or so). After a failed pick
// it chooses another object. Ninety simulated seconds of each show it.
TEST(ClutterOperator, CalibrationS01Trials2And3DoNotGraspTheFlatSheetAgain) {
  for (const int k : {1, 2}) {
    const SceneRun run = study_trial(cluttered(), 1, 0, manual_calibration_spec(cluttered(), 0, k), 90.0);
    EXPECT_LE(notes_with(run, "is flat clutter"), 1) << "trial " << k + 1;
  }
}

// Calibration subject s04's second all-manual trial (scene derive_seed(1, 1,
// 3, 2)): most objects lie in one pile, a tower of five whose top stands
// 11.7 cm high. The operator took the pile's height for each object's
// thickness and kept lowering the fingers onto the tops around the object it
// chose: twelve collisions, failed at the 240 s limit. With the HUD's height
// labels it picks an object with room above the grasp height, grasped at
// half its own thickness above what it lies on.
TEST(ClutterOperator, CalibrationS04Trial2PicksWithoutComingDownOnThePile) {
  const SceneRun run = study_trial(cluttered(), 1, 3, manual_calibration_spec(cluttered(), 3, 1), 120.0);
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success);
  EXPECT_LE(run.result.hard_faults, 2);
}

// Validation scene j = 10 of the bundled cluttered study at level 3 ({xy,
// height, grasp} autonomous: the operator selects and turns; subject s01's
// rig, the plan lowering before it rotates). The operator clicked its
// object; as the robot lowered the camera onto it the tracker's box slid
// off onto a neighbour and then settled on the object, now filling the
// centre of the view, 160 px from where the operator's eye had followed the
// neighbour. The manual yaw found no object near that place, gave up after
// 25.6 s and retried the same, nine times until the 240 s limit (the study
// with 30 trials per level). Having lost its object the operator now takes
// the HUD's target box for it, as a person looks for the box.
TEST(ClutterOperator, ValidationLevel3ManualYawAfterTheRobotsHeightFindsItsObject) {
  const Protocol& protocol = bundled_protocol("bin-picking-cluttered.yaml");
  TrialSpec spec;
  std::vector<int> autonomous;
  for (const char* id : {"xy", "height", "grasp"}) autonomous.push_back(protocol.task.subtask_index(id));
  spec.plan = planner::plan_with_autonomous(protocol.task, autonomous);
  spec.info = {3, "vap+"};
  spec.scene_seed = derive_seed(protocol.seed, 2, 10);
  spec.branch_rotation = -1;
  spec.practice = protocol.validation_practice();
  const SceneRun run = study_trial(protocol, 2, 0, spec, 60.0);
  int yaw_after_height = 0;
  std::string previous;
  for (const nlohmann::json& e : run.events) {
    if (e.value("event", "") != "module_start") continue;
    yaw_after_height += e.value("subtask", "") == "yaw" && previous == "height";
    previous = e.value("subtask", "");
  }
  EXPECT_GE(yaw_after_height, 1) << "the trial no longer turns after the robot's height";
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_EQ(most_soft_errors_in_a_row(run, "yaw"), 0);
}

// Validation scene j = 7 of the bundled cluttered study at level 1 (only the
// height autonomous; subject s18's rig): the operator positioned by hand,
// selected, and the robot lowered the fingers; so close, the view showed no
// box near the object and the HUD no target, and the operator, who had
// watched the robot but not kept the grasp line, gave up the yaw after
// 23.1 s and retried it ten times until the 240 s limit. It now keeps the
// line it sees while the robot works.
TEST(ClutterOperator, ValidationLevel1ManualYawAfterTheRobotsHeightKeepsTheLineItSaw) {
  const Protocol& protocol = bundled_protocol("bin-picking-cluttered.yaml");
  TrialSpec spec;
  spec.plan = planner::plan_with_autonomous(protocol.task, {protocol.task.subtask_index("height")});
  spec.info = {1, "vap+"};
  spec.scene_seed = derive_seed(protocol.seed, 2, 7);
  spec.branch_rotation = -1;
  spec.practice = protocol.validation_practice();
  const SceneRun run = study_trial(protocol, 2, 17, spec, 60.0);
  bool yaw_at_n_yaw_second_h = false;
  for (const nlohmann::json& e : run.events)
    yaw_at_n_yaw_second_h |= e.value("event", "") == "module_start" && e.value("node", "") == "n_yaw_second_h";
  EXPECT_TRUE(yaw_at_n_yaw_second_h) << "the trial no longer turns after the robot's height";
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_EQ(most_soft_errors_in_a_row(run, "yaw"), 0);
}

}  // namespace
}  // namespace vap::study
