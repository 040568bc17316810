// Scenes of the cluttered bin-picking study (resources/studies/
// bin-picking-cluttered.yaml, seed 1) as they were generated with towers
// (scene_replay.hpp: cluttered_protocol_with_towers), replayed in the lockstep
// rig.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "scene_replay.hpp"
#include "sim/sim_world.hpp"

namespace vap::study {
namespace {

const Protocol& cluttered() { return cluttered_protocol_with_towers(); }

// Calibration subject s01's first all-autonomous trial: the target stands in
// a pile of six objects stacked up to 11.8 cm near the image centre. On some
// frames the segmentation merges the pile into one or two blobs, on others it
// splits it into five or six objects. The pick followed its target by centroid
// alone, so it followed the merged blob and, when the pile split again, took
// whichever object was nearest the blob's centroid: the target changed from
// frame to frame, the centring chased it and never converged ("timeout in
// centre" in the xy module, "timeout in align" in the height module, seven
// times in two simulated minutes, until the trial limit). A controller that
// cannot converge is not a module's physical failure (thesis §6.2). The
// target is now the detection of its own size where the arm's motion puts
// it, and the trial completes.
TEST(ClutterAutonomous, S01FirstAutonomousTrialFollowsItsTargetThroughThePile) {
  const SceneRun run = study_trial(cluttered(), 1, 0, autonomous_calibration_spec(cluttered(), 0, 0));
  for (const std::string& n : run.notes) {
    EXPECT_EQ(n.find("timeout in centre"), std::string::npos) << n;
    EXPECT_EQ(n.find("timeout in align"), std::string::npos) << n;
  }
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
}

// Calibration subject s02's first all-autonomous trial (session trial 2:
// scene derive_seed(1, 1, 1, 1)). The premise, from the simulated world:
// object 8 (top 11.8 cm) stands on object 3 (top 6.5 cm) and touches object
// 4, whose top (10.1 cm) is lower than its own; object 9 (8.5 cm) stands on
// the table beside lower neighbours.
TEST(ClutterAutonomous, S02ScenePutsLowerNeighboursBesideItsTallObjects) {
  sim::SimWorld world(cluttered().profile.world);
  world.reset(autonomous_calibration_spec(cluttered(), 1, 0).scene_seed);
  const auto top = [&](int id) { return world.scene().objects.at(static_cast<std::size_t>(id - 1)).height_m; };
  EXPECT_NEAR(world.object_bottom_m(8), top(3), 1e-9);
  EXPECT_GT(top(4), world.object_bottom_m(8) + 0.02);
  EXPECT_LT(top(4), top(8));
  EXPECT_EQ(world.object_bottom_m(9), 0.0);
}

// The trial: in the band around object 8's mask, object 4's top looked like
// its support (thickness 2.2 cm instead of 5.3 cm) and the grasp went 1.7 cm
// too high on every attempt ("wrong height"), and the target, lost for two
// frames while the arm centred, was taken over by a piece of the clutter at
// the table's height, whose close-up check found the pile in the fingers'
// way ("descent would collide", 86 mm). The support is now read under the
// object where the camera sees past its edge (object 8's true grasp height
// leaves a finger on object 4: it is not chosen), and the target is followed
// only at its own height. The first attempt grasps, lifts and holds (the
// world's own test of the grasp height) without a fault.
TEST(ClutterAutonomous, S02FirstAutonomousTrialGraspsAtTheRightHeightFirstTime) {
  const SceneRun run = study_trial(cluttered(), 1, 1, autonomous_calibration_spec(cluttered(), 1, 0));
  for (const std::string& n : run.notes) {
    EXPECT_EQ(n.find("wrong height"), std::string::npos) << n;
    EXPECT_EQ(n.find("descent would collide"), std::string::npos) << n;
  }
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  EXPECT_EQ(run.result.hard_faults, 0);
}

}  // namespace
// Calibration subject s09's third all-autonomous trial (session trial 6) of
// the bundled cluttered study (spread heaps). With the scene left as it is
// after each restart, the robot chose object 3 again and again and misjudged
// its height every time (fingertips 3.95 cm, grasp height 2.5 cm: "wrong
// height", 32 times until the 240 s limit). With the protocol's
// restart_scene `new`, the first restart lays the bin out again (the session
// says with which seed) and the trial ends: a restart is an attempt like the
// first, as the expected cost assumes.
TEST(ClutterAutonomous, S09Trial6StuckOnOneSceneEndsOnceTheBinIsLaidOutAgain) {
  const Protocol& relaid = bundled_protocol("bin-picking-cluttered.yaml");
  ASSERT_EQ(relaid.restart_scene, RestartScene::New);
  const TrialSpec spec = autonomous_calibration_spec(relaid, 8, 2);

  const SceneRun same = study_trial(with_same_scene_restarts("bin-picking-cluttered.yaml"), 1, 8, spec, 60.0);
  EXPECT_NE(same.result.outcome, planner::TrialOutcome::Success);
  EXPECT_GE(same.result.hard_faults, 5);
  for (const std::string& n : same.notes) EXPECT_EQ(n.find("laid out again"), std::string::npos) << n;

  const SceneRun run = study_trial(relaid, 1, 8, spec, 90.0);
  EXPECT_EQ(run.result.outcome, planner::TrialOutcome::Success) << run.result.reason;
  ASSERT_GE(run.result.hard_faults, 1);  // the first scene is still the one it fails on
  const std::string first_relay =
      "scene laid out again for run 2: scene seed " + std::to_string(relaid_scene_seed(spec.scene_seed, 2));
  int relays = 0;
  for (const std::string& n : run.notes) relays += n.find("scene laid out again for run ") == 0 ? 1 : 0;
  EXPECT_EQ(relays, run.result.hard_faults);  // one new scene per restart
  EXPECT_NE(std::find(run.notes.begin(), run.notes.end(), first_relay), run.notes.end()) << first_relay;
}

}  // namespace vap::study
