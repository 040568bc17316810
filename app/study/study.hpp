// Runs a study: calibration, estimation, prediction, validation, report data
// (docs/studies.md). The thesis's loop (chapter 6): all-manual and
// all-autonomous trials measure every module (§6.1, §5.2), the recorded
// sessions give the estimates (table 6.2), VAP+ plans each autonomy level on
// the estimated task and predicts its cost, and trials at each level measure
// the real cost (tables 6.3, 6.4).
//
// Predictions come only from the recorded calibration sessions, through the
// planner code `vap-stats --into` and `vap-plan` use (read_sessions,
// compute_stats, write_estimates_into, evaluate_plan), never from the
// simulator's parameters.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "operator/sim_operator.hpp"
#include "planner/session_stats.hpp"
#include "planner/task.hpp"
#include "study/protocol.hpp"
#include "study/rig.hpp"
#include "study/study_result.hpp"

namespace vap::study {

// The size of a `--quick` study.
constexpr int kQuickSubjects = 5;
constexpr int kQuickTrialsPerMode = 3;
constexpr int kQuickTrialsPerLevel = 5;

struct Progress {
  std::string phase;         // "calibration" or "validation"
  int done = 0, total = 0;   // trials of the phase
  double elapsed_s = 0.0;    // wall seconds since the study started
  double remaining_s = 0.0;  // estimate for the phase, from its mean wall time per trial
};
// "vap-study: calibration: trial 3/10, elapsed 0:42, remaining ~1:38".
std::string progress_line(const Progress& progress);

// How the trials run: `fast`, the lockstep TrialRig in this process
// (simulated time, reproducible); `ros`, a RosTrialRig per subject on the
// real ROS stack (study/ros_trial_rig.hpp), one rig at a time.
enum class StudyMode { kFast, kRos };
const char* to_string(StudyMode mode);  // "fast", "ros"

// Makes the rig of one subject's session (RigConfig), for the subject, with
// the seed of its trials' noise.
using RigFactory =
    std::function<std::unique_ptr<Rig>(const RigConfig& config, const simop::Subject& subject, std::uint64_t seed)>;

struct StudyOptions {
  StudyMode mode = StudyMode::kFast;
  // The rigs of the ROS mode (vap-study makes them over its RosStation); the
  // fast mode makes TrialRigs when this is empty.
  RigFactory make_rig;
  std::string out_dir;                      // created; must be empty or absent
  std::optional<std::uint64_t> seed;        // replaces the protocol's seed
  bool quick = false;                       // kQuick* sizes
  std::optional<int> subjects;              // after --quick
  std::optional<int> trials_per_mode;       // calibration, after --quick
  std::optional<int> trials_per_level;      // validation, after --quick
  std::optional<std::vector<int>> levels;   // validation levels, replacing the protocol's
  std::optional<double> max_trial_s;        // simulated seconds before a trial is stopped
  int jobs = 2;                             // worker threads over subjects (the ROS mode: 1)
  int interval_samples = 2000;              // Monte Carlo draws per predicted interval
  const std::atomic<bool>* stop = nullptr;  // set: running trials abort, no new ones start
  // Called after every trial, from the worker threads one at a time.
  std::function<void(const Progress&)> progress;
};

// The protocol resized by --quick and the overrides. estimate_from_trial is
// capped at the calibration's trials per mode. Throws std::invalid_argument
// for a size below 1, a level outside 0..(subtasks) or given twice, or a
// trial limit that is not positive.
Protocol sized_protocol(Protocol protocol, const StudyOptions& options);

// One seed per trial, subject or phase from the study's seed (SplitMix64
// finaliser over the parts), so that each part is reproducible on its own,
// whatever the number of threads.
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0);

// Subject s's calibration round k (0-based), in the order it runs: an
// all-manual trial (scene derive_seed(seed, 1, s, 2k)), an all-autonomous
// one (2k + 1), then, when the round is counted (k + 1 >=
// estimate_from_trial), each mixed plan m (scene derive_seed(seed, 1, s,
// (m + 1) << 32 | k)): every trial at practice k + 1, with the round's branch
// rotation (s * trials_per_mode + k, or the policy without rotate_branches).
std::vector<TrialSpec> calibration_round(const Protocol& protocol, int s, int k);

// The estimation step (what `vap-stats SESSIONS --into OUT` does, with the
// protocol's choice of practice trials): reads the sessions, keeps each
// subject's all-manual trials from the calibration's estimate_from_trial on
// (all of its all-autonomous trials), estimates under the thesis's blame
// rule and writes the task file with the estimates to `out_path`. With
// calibration.per_node, also each module's success at every node of a
// subtask that runs at several, written as the edges' explicit p.
struct EstimatedTask {
  planner::Task task;                                // parsed back from out_path
  std::vector<planner::ModuleEstimate> evidence;     // the estimates written
  std::vector<planner::NodeEstimate> node_evidence;  // the node estimates written (per_node only)
  int trials = 0;                                    // calibration trials recorded (finished, not aborted)
  int trials_used = 0;                               // of them, the ones estimated from
  // What the estimation could not use or left as it was, in words: bad
  // session lines, estimates the task has no module or node for, groups that
  // keep their author's explicit p (as vap-stats --into warns).
  std::vector<std::string> warnings;
};
// Throws std::runtime_error when the sessions or the task cannot be read or
// the file cannot be written.
EstimatedTask estimate_task(const Protocol& protocol, const std::vector<std::string>& session_dirs,
                            const std::string& out_path);

// The predicted cost of each validated level on the estimated task: the
// planner's level plans (VAP+ or VAP), evaluate_plan's expected cost and the
// Monte Carlo interval (planner::predicted_cost_interval, with the node
// evidence when there is some).
std::vector<LevelResult> predict_levels(const Protocol& protocol, const EstimatedTask& estimated, int samples,
                                        std::uint64_t seed);

// The 95% Student t interval of a mean of n values with sample variance
// `variance`; [mean, mean] when n < 2 (no spread is known).
RangeCi t_interval(double mean, double variance, int n);

// Fills each level's measured mean, interval and trial counts from the
// validation sessions' level summaries (the fixed-level summary of vap-stats);
// the interval is the t interval cut at 0 below.
void measure_levels(const std::vector<std::string>& session_dirs, const planner::Task& task,
                    std::vector<LevelResult>& levels);

// error_pct per measured level with a finite prediction (NaN otherwise), the
// mean absolute error over those, and both optima (least cost; the lower
// level on a tie); -1 when none is known.
void summarise(StudyResult& result);

// Runs the whole study into options.out_dir and returns what it found (also
// when stopped: then result.complete is false and result.stopped says where).
// Writes the session folders and estimated-task.yaml; the caller writes the
// report files (study/report.hpp). Throws std::invalid_argument when the
// output folder is not empty, std::runtime_error when a phase cannot run
// (unwritable folder, a rig that fails).
StudyResult run_study(const Protocol& protocol, const StudyOptions& options);

}  // namespace vap::study
