// Scenes of the cluttered bin-picking study (resources/studies/
// bin-picking-cluttered.yaml, seed 1), replayed in the lockstep rig.
#include <gtest/gtest.h>

#include <string>

#include "scene_replay.hpp"

namespace vap::study {
namespace {

const Protocol& cluttered() { return bundled_protocol("bin-picking-cluttered.yaml"); }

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

}  // namespace
}  // namespace vap::study
