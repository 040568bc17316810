// Replaying one trial of a bundled study in the lockstep rig, exactly as
// vap-study runs it (study.cpp: the rig's seed, the scene's seed, the branch
// rotation and the practice), for regression tests of scenes that used to fail
// the same way on every attempt.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "study/protocol.hpp"
#include "study/trial_rig.hpp"

namespace vap::study {

// The notes and the result of one recorded trial.
struct SceneRun {
  TrialResult result;
  std::vector<nlohmann::json> events;  // the session's events, in order
  std::vector<std::string> notes;      // the text of its note events
};

// A bundled study protocol by its file name under resources/studies, loaded once.
const Protocol& bundled_protocol(const std::string& file_name);

// A bundled protocol with restart_scene `same`: the regression tests of
// restarts were found when a restart met the scene as the failed attempt
// left it, and replay it so.
const Protocol& with_same_scene_restarts(const std::string& file_name);

// The cluttered study's protocol (bin-picking-cluttered.yaml) with the scenes
// its generator made before piles were bounded and heaps spread out:
// scene.clutter_max_levels 8 and clutter_new_heap_probability 0.2 instead of
// the bundled 2 and 0.5, dense heaps with towers of up to five objects, and
// restart_scene `same`. The random draws are the same, so the scenes are the
// ones the cluttered regression tests were found on.
const Protocol& cluttered_protocol_with_towers();

// One trial of `protocol` as vap-study runs it: on subject s's rig of `phase`
// (study.cpp: rig seed derive_seed(seed, phase, s); 1 calibration,
// 2 validation), stopped after `max_trial_s` simulated seconds; printed.
SceneRun study_trial(const Protocol& protocol, int phase, int s, const TrialSpec& spec, double max_trial_s = 60.0);

// Subject s's (k+1)-th all-manual calibration trial (study.cpp
// calibration_work: scene derive_seed(seed, 1, s, 2k), branch rotation
// s * trials_per_mode + k, practice k + 1).
TrialSpec manual_calibration_spec(const Protocol& protocol, int s, int k);

// Subject s's (k+1)-th all-autonomous calibration trial (scene
// derive_seed(seed, 1, s, 2k + 1), the same rotation and practice).
TrialSpec autonomous_calibration_spec(const Protocol& protocol, int s, int k);

// The longest run of soft errors of `subtask` one after the other in a trial.
int most_soft_errors_in_a_row(const SceneRun& run, const std::string& subtask);

}  // namespace vap::study
