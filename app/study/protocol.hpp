// A study protocol (format vap-study/1, resources/studies/*.yaml;
// docs/studies.md): the task file, the scene profile, the subjects, the
// calibration phase and the validation phase.
//
// The phases follow the thesis's study (chapter 6, §6.1 and §5.2): subjects
// first do all-manual and all-autonomous trials, whose recorded modules give
// the estimates (table 6.2 uses each subject's third trial); VAP+ (or VAP)
// then plans every autonomy level on the estimated task, and trials at each
// level measure what the plans really cost (tables 6.3, 6.4).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/task.hpp"
#include "sim/scene_profile.hpp"
#include "study/rig.hpp"

namespace vap::study {

// A protocol that cannot be read or is wrong: what() is
// "FILE:LINE: KEY: what is wrong" (LINE 0 when the file itself is at fault).
class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class StudyPlanner : std::uint8_t { VapPlus, Vap };
const char* to_string(StudyPlanner planner);  // "vap+", "vap" (as planner::PlanInfo::planner)

struct CalibrationSpec {
  int trials_per_mode = 3;  // per subject, all-manual and all-autonomous each
  // Which all-manual trials of a subject feed the estimates: its k-th and
  // later (thesis table 6.2 takes the third trial, after practice). The
  // autonomous modules do not learn, so every all-autonomous trial counts.
  // Capped at trials_per_mode when a smaller study is asked for (--quick).
  int estimate_from_trial = 1;
  // Rotate the branch choices trial by trial so that every transition of the
  // task graph is sampled (thesis §5.2); false: the executive's policy.
  bool rotate_branches = true;
  // Estimate each module's success per task graph node where its subtask
  // runs at several, and write those into the estimated task as explicit
  // edge p (planner::estimate_nodes, write_estimates_into). false: the
  // thesis's one p per module, pooled over the nodes. Where the order of two
  // subtasks changes how well they go (§6.2.1: lowering before rotating
  // worked better for users), the pooled p predicts neither order.
  bool per_node = false;
  // Plans besides all-manual and all-autonomous, each as its autonomous
  // subtasks (task indices, task order): where a module's success depends on
  // which agent did an earlier subtask (the task graph then carries that as
  // nodes selected by `when`), the all-or-nothing trials never run it in the
  // context a mixed level does. They run only in the rounds whose trials
  // feed the estimates (estimate_from_trial on): a mixed plan has manual
  // modules, whose earlier rounds are practice.
  std::vector<std::vector<int>> mixed;
};

struct ValidationSpec {
  StudyPlanner planner = StudyPlanner::VapPlus;
  int trials_per_level = 10;
  std::vector<int> levels;  // the levels run, ascending; all 0..K when the file says `all`
  // The practice of the subjects in validation trials (the operator model's
  // trial count); 0: the calibration's estimate_from_trial, so that the
  // prediction and the measurement describe equally practised operators.
  int practice = 0;
};

struct Protocol {
  std::string path;           // as given
  std::string name;           // the study's name (default: the task's)
  std::string task_path;      // resolved against the protocol's folder
  planner::Task task;         // loaded and validated
  std::string task_text;      // the text `task` was parsed from (the estimates are written into it)
  std::string profiles_path;  // resolved against the protocol's folder
  sim::SceneProfile profile;  // the named profile
  int subjects = 25;
  std::uint64_t population_seed = 1;
  std::uint64_t seed = 1;      // scenes and trial noise; vap-study --seed overrides it
  double max_trial_s = 240.0;  // simulated seconds before a trial is stopped
  // After a hard fault, in both phases: the scene as it is, or laid out again.
  RestartScene restart_scene = RestartScene::Same;
  CalibrationSpec calibration;
  ValidationSpec validation;

  // The practice of validation trials (ValidationSpec::practice resolved).
  int validation_practice() const;
};

// Reads and validates a vap-study/1 protocol, with its task file and scene
// profile (their errors are reported after the protocol's line of the key
// that names them). Throws ProtocolError.
Protocol load_protocol(const std::string& path);

}  // namespace vap::study
