// A trial rig: one simulated subject at the station, recording one session
// folder (session.json + events.jsonl); run_trial() runs one trial under a
// plan and returns when it ends. Two rigs implement it: TrialRig (vap-study
// --fast: everything in lockstep in one process, simulated time) and
// RosTrialRig (the ROS mode: the station's core over the ROS link to
// vap-sim-robot, in real time on the simulator's clock).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "planner/executive.hpp"
#include "planner/task.hpp"
#include "sim/scene_profile.hpp"

namespace vap::study {

// What a restart after a hard fault (thesis §6.2.1) does to the scene: the
// arm always goes back to the imaging pose; with New the experimenter also
// lays the bin out again (a scene of its own seed, relaid_scene_seed), so
// that a scene the robot or the operator cannot do does not cost every
// restart of the trial until its limit.
enum class RestartScene : std::uint8_t { Same, New };
const char* to_string(RestartScene restart);  // "same", "new" (as the protocol's restart_scene)

// The seed of the scene laid out for run `task_run` (2, 3, ...) of the trial
// whose first scene is `scene_seed`: the same in both rigs, so a re-laid
// scene is replayable.
std::uint64_t relaid_scene_seed(std::uint64_t scene_seed, int task_run);

struct RigConfig {
  planner::Task task;
  std::string task_path;  // recorded in session.json
  sim::SceneProfile profile;
  std::string session_dir;     // created; must not hold a session yet
  std::string condition;       // session.json condition (e.g. "calibration")
  double max_trial_s = 240.0;  // simulated seconds before the trial is stopped
  RestartScene restart_scene = RestartScene::Same;
  const std::atomic<bool>* stop = nullptr;  // set: the running trial is aborted, run_trial returns
};

struct TrialSpec {
  planner::Plan plan;
  planner::PlanInfo info;  // level and planner name as recorded
  std::uint64_t scene_seed = 1;
  // Branch choices at nodes where the executive waits for one: the k-th
  // choice of the trial takes group (branch_rotation + k) % count, so that a
  // calibration protocol samples every transition. Negative: the plan's
  // policy chooses (validation trials run each level's plan as planned).
  int branch_rotation = 0;
  int practice = 1;  // this subject's trial count so far + 1
};

struct TrialResult {
  planner::TrialOutcome outcome = planner::TrialOutcome::Failure;
  double duration_s = 0.0;  // as recorded (trial_end), simulated seconds
  int modules = 0;          // module runs
  int soft_errors = 0;
  int hard_faults = 0;
  std::string reason;   // the trial_end reason
  double wall_s = 0.0;  // real seconds it took
  double cpu_s = 0.0;   // CPU seconds of the thread that ran it (independent of the machine's load)
};

class Rig {
 public:
  Rig() = default;
  virtual ~Rig() = default;
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;
  // Throws std::runtime_error when the trial cannot run (it did not start,
  // the robot cannot be reset).
  virtual TrialResult run_trial(const TrialSpec& spec) = 0;
  virtual void close() = 0;  // closes the session (also done by the destructor)
};

}  // namespace vap::study
