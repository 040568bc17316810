// What a study found (vap-study's study.json, format vap-study/1, and the
// report drawn from it). Paths are relative to the study's output folder.
#pragma once

#include <string>
#include <vector>

namespace vap::study {

struct RangeCi {
  double low = 0.0, high = 0.0;
};

struct LevelResult {
  int level = 0;
  std::vector<std::string> autonomous;  // subtask ids run autonomously
  double predicted = 0.0;               // expected cost of the level's plan on the estimated task
  RangeCi predicted_ci;                 // 95% Monte Carlo interval (planner/uncertainty.hpp)
  int trials = 0;                       // validation trials run (not aborted)
  int successes = 0;
  double measured_mean = 0.0;  // mean trial duration
  RangeCi measured_ci;         // 95% t interval of the mean
  double error_pct = 0.0;      // 100 (measured - predicted) / measured
  double measured_sd = 0.0;    // standard deviation of the trial durations
};

struct AssumptionFinding {
  std::string module;    // "grasp (manual)"
  std::string test;      // "mode-context (Fisher)" or "failure model"
  double p_value = 1.0;  // Fisher's; 1 for the failure-model check
  bool violated = false;
  std::string detail;
  // Last, so that aggregate initialisations written before it stay valid.
  bool testable = true;  // false: the data could not test it (e.g. one context only)
};

struct StudyResult {
  std::string format = "vap-study/1";
  std::string task;           // task name
  std::string protocol;       // protocol file as given
  std::string profile;        // scene profile name
  std::string restart_scene;  // the protocol's restart_scene: "same" or "new" ("" in files without it)
  std::string mode = "fast";  // "fast" (lockstep, one process) or "ros"
  unsigned long long seed = 1;
  bool quick = false;
  std::string estimated_task;  // "estimated-task.yaml"
  std::vector<std::string> calibration_sessions;
  int calibration_trials = 0;
  // The protocol's calibration.mixed plans, each as its autonomous subtask ids.
  std::vector<std::vector<std::string>> calibration_mixed;
  std::vector<std::string> estimation_warnings;  // EstimatedTask::warnings
  std::vector<std::string> validation_sessions;
  std::vector<LevelResult> levels;
  int predicted_optimum = -1;
  int measured_optimum = -1;
  double mean_abs_error_pct = 0.0;
  // What the validation's own sampling explains (summarise()): the average
  // error exact predictions would still show, the trials per level that
  // would bring it to 10%, and how many predictions lie inside the measured
  // mean's 95% interval (of the levels in the average).
  double sampling_error_pct = 0.0;
  int trials_for_10pct = 0;
  int predictions_inside_measured_ci = 0;
  std::vector<AssumptionFinding> assumptions;
  bool complete = true;      // false: interrupted; the report says what ran
  std::string stopped;       // why it stopped early, "" when complete
  double elapsed_s = 0.0;    // wall time
  double simulated_s = 0.0;  // simulated time over all trials
};

}  // namespace vap::study
