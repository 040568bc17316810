// Scenes of the uncluttered bin-picking study (resources/studies/
// bin-picking-uncluttered.yaml, seed 1) on which an all-autonomous trial used
// to fail the same way on every attempt (the planning model, E = A/(1-F), takes
// each attempt after a reset as a fresh draw): calibration subject s04's and
// s23's fourth trials, s23's second, and validation scene j = 9 (all
// autonomous, and at level 4 with the XY manual). Each runs in the lockstep
// rig as vap-study runs it, with a shorter trial limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "behaviors/pick_behavior.hpp"
#include "planner/task.hpp"
#include "scene_replay.hpp"
#include "sim/sim_world.hpp"
#include "study/protocol.hpp"
#include "study/study.hpp"
#include "study/trial_rig.hpp"

namespace vap::study {
namespace {

// The uncluttered study's protocol, whose scenes these are.
const Protocol& uncluttered() { return with_same_scene_restarts("bin-picking-uncluttered.yaml"); }

// The scene's premise (what made every attempt collide before the clearance
// check allowed for the camera mount's tolerance): the object nearest the
// image centre, object 3 (a 10.2 x 7.25 cm box, 3.2 cm tall), leaves the open
// fingers 5.75 mm of room per side across its short side, and this scene's
// camera mount error is 5.4 mm along the closing axis: centring the camera
// on it put a finger on the edge of its top, every time.
TEST(PickSceneRegression, TheSceneLeavesLessRoomThanTheMountToleranceForItsNearestObject) {
  const Protocol& protocol = uncluttered();
  const sim::SimConfig& sc = protocol.profile.world;
  sim::SimWorld world(sc);
  world.reset(derive_seed(protocol.seed, 1, 3, 3));
  const vision::TabletopObject& o = world.scene().objects.at(2);
  const double room_m = sc.opening_m / 2.0 - sc.finger_radius_m - std::min(o.length_m, o.width_m) / 2.0;
  std::printf("[pick scene regression] object 3: %.4f x %.4f m, room per side %.4f m; mount error (%.4f, %.4f) m\n",
              o.length_m, o.width_m, room_m, world.camera_mount_error().dx_m, world.camera_mount_error().dy_m);
  EXPECT_GT(room_m, 0.0);  // pickable in principle
  EXPECT_LT(room_m, behaviors::PickBehaviorConfig{}.mount_tolerance_m);
  EXPECT_GT(std::abs(world.camera_mount_error().dx_m), 0.9 * room_m);
}

// Subject `s`'s fourth calibration trial, all-autonomous (study.cpp
// calibration_work: scene derive_seed(seed, 1, s, 3), branch rotation
// 3 s + 1, practice 2).
TrialResult fourth_calibration_trial(int s) {
  return study_trial(uncluttered(), 1, s, autonomous_calibration_spec(uncluttered(), s, 1)).result;
}

// The trial itself: the selector now ranks object 3 as having no room for
// the fingers and picks another object, so the trial succeeds without a hard
// fault (it used to collide on every attempt until the 240 s limit).
TEST(PickSceneRegression, UnclutteredStudySubject4Trial4AllAutonomousSucceeds) {
  const TrialResult r = fourth_calibration_trial(3);
  EXPECT_EQ(r.outcome, planner::TrialOutcome::Success) << r.reason;
  EXPECT_EQ(r.hard_faults, 0);
}

// Calibration subject s23's fourth trial (scene derive_seed(1, 1, 22, 3),
// branch rotation 67, practice 2): the all-autonomous trial used to fail the
// grasp "not aligned: closing axis 10.5-11.2 deg off the short side of object
// 2" three times in a row, then slip.
TEST(PickSceneRegression, UnclutteredStudySubject23Trial4AllAutonomousSucceeds) {
  const TrialResult r = fourth_calibration_trial(22);
  EXPECT_EQ(r.outcome, planner::TrialOutcome::Success) << r.reason;
  EXPECT_EQ(r.hard_faults, 0);
}

// Validation trial j at the all-autonomous level on subject s's rig
// (study.cpp validation_work: scene derive_seed(seed, 2, j), the plan's
// policy, the validation practice).
SceneRun all_autonomous_validation_trial(int j, int s) {
  const Protocol& protocol = uncluttered();
  TrialSpec spec;
  spec.plan = planner::plan_with_autonomous(protocol.task, protocol.task.switchable());
  spec.info = {static_cast<int>(protocol.task.switchable().size()), "vap+"};
  spec.scene_seed = derive_seed(protocol.seed, 2, static_cast<std::uint64_t>(j));
  spec.branch_rotation = -1;
  spec.practice = protocol.validation_practice();
  return study_trial(protocol, 2, s, spec);
}

// Validation scene j = 9 (derive_seed(1, 2, 9)): the object nearest the image
// centre, object 1 (6.8 cm tall), leaves the open fingers more room than the
// mount tolerance on both sides.
TEST(PickSceneRegression, ValidationScene9sTallObjectLeavesTheFingersRoom) {
  const Protocol& protocol = uncluttered();
  const sim::SimConfig& sc = protocol.profile.world;
  sim::SimWorld world(sc);
  world.reset(derive_seed(protocol.seed, 2, 9));
  const vision::TabletopObject& o = world.scene().objects.at(0);
  const double room_m = sc.opening_m / 2.0 - sc.finger_radius_m - std::min(o.length_m, o.width_m) / 2.0;
  std::printf("[pick scene regression] validation scene 9, object 1: %.4f x %.4f x %.4f m, room per side %.4f m\n",
              o.length_m, o.width_m, o.height_m, room_m);
  EXPECT_GT(o.height_m, 0.06);
  EXPECT_GT(room_m, behaviors::PickBehaviorConfig{}.mount_tolerance_m);
}

// The trial on that scene: the descent's close-up check used to test the line
// of sight to each fingertip, so close up (where the sight lines to fingers
// 5 cm out are steeper) the tall object's own top hid its fingertips and the
// descent was refused, while from high up the selector had ranked the object
// clear: "descent would collide: finger over a surface 33 mm above the grasp
// height" on attempt after attempt (23 hard faults, success after 147 s).
// Both checks now test where the fingers will be, in metres: the descent goes
// on and no fault repeats (a slip, a physical draw, may still fail one grasp).
TEST(PickSceneRegression, UnclutteredValidationScene9AllAutonomousIsNotRefusedCloseUp) {
  const SceneRun run = all_autonomous_validation_trial(9, 9);
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_LE(run.result.hard_faults, 1);
  for (const std::string& n : run.notes) EXPECT_EQ(n.find("descent would collide"), std::string::npos) << n;
}

// Calibration subject s01's fifth trial of the --quick study (all manual:
// scene derive_seed(1, 1, 0, 4), branch rotation 2 = s * 3 + k, practice 3):
// the operator's yaw twist stops a finger against object 1's side (a hard
// fault), and the reset move's way up rubs it. That used to reach the next
// module as a fault of its own: the manual selection "collided" 0.03 s after
// it started. The reset move is the restart, not a module: the session notes
// it and no other module is charged.
TEST(PickSceneRegression, AFaultDuringTheResetMoveIsNotChargedToTheNextModule) {
  const Protocol& protocol = uncluttered();
  const SceneRun run = study_trial(protocol, 1, 0, manual_calibration_spec(protocol, 0, 2));
  int during_reset = 0, hard_faults = 0;
  for (const std::string& n : run.notes) {
    during_reset += n.rfind("during the reset move: collision", 0) == 0;
    hard_faults += n.rfind("hard fault: ", 0) == 0;
  }
  EXPECT_GE(during_reset, 1) << "the scene no longer shows the case";
  EXPECT_EQ(hard_faults, run.result.hard_faults);
  // No module is charged a fault before it could act (the selection used to
  // "collide" in its first tick).
  for (const nlohmann::json& e : run.events) {
    if (e.value("event", "") != "module_end" || e.value("outcome", "") != "hard_fault") continue;
    EXPECT_GT(e.value("duration", 0.0), 0.1) << e.dump();
  }
}

// Calibration subject s15's first trial (all manual: scene derive_seed(1, 1,
// 14, 0), branch rotation 42 = s * 3 + k, practice 1): the manual yaw module
// never converged; the operator gave up after give_up_s (29.3 s) and pressed
// E, and every retry did the same until the 240 s limit (seven soft errors in
// a row). A retry is now a fresh attempt and the steering converges.
TEST(PickSceneRegression, UnclutteredStudySubject15Trial1ManualYawConverges) {
  const Protocol& protocol = uncluttered();
  const SceneRun run = study_trial(protocol, 1, 14, manual_calibration_spec(protocol, 14, 0));
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_LE(most_soft_errors_in_a_row(run, "yaw"), 2);
}

// Calibration subjects s08's second and s17's third all-manual trials
// (session trials 3 and 5; manual_calibration_spec(protocol, 7, 1) and
// (16, 2)): after a hard fault and the restart, the manual yaw gave up and
// was retried with identical durations (25.5 s and 21.4 s, six and seven
// times) until the 240 s limit; the yaw's view showed no box from its first
// tick, and the operator had seen the line only in earlier modules.
TEST(PickSceneRegression, UnclutteredStudyManualYawAfterARestartDoesNotLoop) {
  const Protocol& protocol = uncluttered();
  for (const auto& [s, k] : {std::pair{7, 1}, std::pair{16, 2}}) {
    const SceneRun run = study_trial(protocol, 1, s, manual_calibration_spec(protocol, s, k));
    EXPECT_LE(most_soft_errors_in_a_row(run, "yaw"), 2) << "s" << s + 1;
  }
}

// Calibration subject s23's second trial (all autonomous: scene
// derive_seed(1, 1, 22, 1), branch rotation 66 = s * 3 + k, practice 1): the
// robot chose object 4, an irregular 7-sided outline 7.6 x 5.3 cm, and the
// vision's grasp line (the short side of its minimal-area box) was ~31 deg
// off the line across its least width, which the simulator's grasp tests: the
// grasp failed "not aligned: closing axis 30.5-31.1 deg off the short side" 8
// times. The grasp line is now across the least width.
TEST(PickSceneRegression, UnclutteredStudySubject23Trial2GraspsTheIrregularObjectAligned) {
  const Protocol& protocol = uncluttered();
  const SceneRun run = study_trial(protocol, 1, 22, autonomous_calibration_spec(protocol, 22, 0));
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  for (const std::string& n : run.notes) EXPECT_EQ(n.find("not aligned"), std::string::npos) << n;
}

// Validation subject s25's second trial (level 4: only the XY manual; scene
// derive_seed(1, 2, 9), the rig of phase 2 and subject 24, practice 3): the
// robot's grasp slipped, the task restarted, and the manual XY never ended:
// nine soft errors of 23.4 s each until the 240 s limit. The operator had
// not seen the restart (it inferred restarts from a manual module asked
// again, and XY was its only one) and kept following the centre of the view
// it had centred before the reset. It now reads the restart off the task
// strip and steers to the object in the new view.
TEST(PickSceneRegression, UnclutteredValidationLevel4ManualXYAfterARestartEnds) {
  const Protocol& protocol = uncluttered();
  TrialSpec spec;
  std::vector<int> autonomous;
  for (const char* id : {"yaw", "select", "height", "grasp"}) autonomous.push_back(protocol.task.subtask_index(id));
  spec.plan = planner::plan_with_autonomous(protocol.task, autonomous);
  spec.info = {4, "vap+"};
  spec.scene_seed = derive_seed(protocol.seed, 2, 9);
  spec.branch_rotation = -1;
  spec.practice = protocol.validation_practice();
  const SceneRun run = study_trial(protocol, 2, 24, spec);
  EXPECT_GE(run.result.hard_faults, 1) << "the scene no longer shows the case (the grasp's slip)";
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_LE(most_soft_errors_in_a_row(run, "xy"), 2);
}

// Calibration subject s03's first trial (all manual: manual_calibration_spec
// (protocol, 2, 0), branch rotation 0): after the second restart the branch
// rotation positions first, the HUD's box is left on the object whose grasp
// failed, and the operator centred another object; as the camera moved, the
// failed object left the view and the tracker's box jumped onto the object
// being centred, which the operator then would not follow (a stale box's
// object): four soft errors of 28.6 s in a row until the limit. The box is
// no longer stale once it jumps.
TEST(PickSceneRegression, UnclutteredStudySubject3Trial1XYFirstFollowsItsObjectUnderAJumpedBox) {
  const Protocol& protocol = uncluttered();
  const SceneRun run = study_trial(protocol, 1, 2, manual_calibration_spec(protocol, 2, 0), 120.0);
  int xy_first = 0;
  for (const nlohmann::json& e : run.events)
    xy_first += e.value("event", "") == "module_start" && e.value("node", "") == "n_xy_manual_first";
  EXPECT_GE(xy_first, 2) << "the trial no longer positions first after a restart";
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_LE(most_soft_errors_in_a_row(run, "xy"), 2);
}

// Validation scene j = 5 at a level whose plan runs the XY autonomously and
// the yaw manually ({xy, grasp}; subject s01's rig, the rotate-first branch):
// the operator clicked its object, the robot centred it, and the manual yaw
// looked for the object where it had been clicked, found none there, gave up
// after 25.6 s and retried the same until the limit. The operator now
// watches its object while the robot moves the camera.
TEST(PickSceneRegression, UnclutteredManualYawAfterTheRobotsXYFindsItsObject) {
  const Protocol& protocol = uncluttered();
  TrialSpec spec;
  std::vector<int> autonomous;
  for (const char* id : {"xy", "grasp"}) autonomous.push_back(protocol.task.subtask_index(id));
  spec.plan = planner::plan_with_autonomous(protocol.task, autonomous);
  spec.info = {2, "vap+"};
  spec.scene_seed = derive_seed(protocol.seed, 2, 5);
  spec.branch_rotation = 1;  // the plan's group at n_xy: rotate, then lower
  spec.practice = protocol.validation_practice();
  const SceneRun run = study_trial(protocol, 2, 0, spec);
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_LE(most_soft_errors_in_a_row(run, "yaw"), 2);
}

// Cluttered calibration s02 trial 1 (on the scenes with towers), all manual,
// positioning before the selection: as the camera moved, the pile's segmentation lost the chosen
// object's box for seconds; the operator kept the place it had seen it,
// 90 px off the object once the view had slid, found no box there and gave
// up after 29.7 s, eight times until the 240 s limit. Its eye now follows
// the sliding view.
TEST(PickSceneRegression, ClutteredStudySubject2Trial1XYFirstKeepsItsObjectWhileItsBoxFlickers) {
  const Protocol& protocol = cluttered_protocol_with_towers();
  const SceneRun run = study_trial(protocol, 1, 1, manual_calibration_spec(protocol, 1, 0), 70.0);
  int xy_done = 0;
  for (const nlohmann::json& e : run.events)
    xy_done +=
        e.value("event", "") == "module_end" && e.value("subtask", "") == "xy" && e.value("outcome", "") == "success";
  EXPECT_GE(xy_done, 1);
  EXPECT_LE(most_soft_errors_in_a_row(run, "xy"), 1);
}

}  // namespace
}  // namespace vap::study
