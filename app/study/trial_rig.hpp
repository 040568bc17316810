// One simulated subject at the station, in lockstep and in one process (the
// `--fast` mode of vap-study): the simulated world, the renderer and the
// vision pipeline on its noisy frames, the station's real control loop,
// trial runner (executive, pick runner, behaviours, e-stop policy) and
// session recorder, and the simulated operator doing the manual modules
// through the joystick state and HUD clicks. Time is simulated: a 30 Hz tick
// with the physics stepped under it, the recorder's clock on the same time,
// so a session is reproducible from its seeds and runs as fast as the CPU.
//
// A rig records one session folder (session.json + events.jsonl) for its
// subject; run_trial() runs one trial under a plan and returns when it ends.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "operator/sim_operator.hpp"
#include "planner/executive.hpp"
#include "planner/task.hpp"
#include "sim/scene_profile.hpp"

namespace vap::study {

struct RigConfig {
  planner::Task task;
  std::string task_path;  // recorded in session.json
  sim::SceneProfile profile;
  std::string session_dir;                  // created; must not hold a session yet
  std::string condition;                    // session.json condition (e.g. "calibration")
  double max_trial_s = 240.0;               // simulated seconds before the trial is stopped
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
  double duration_s = 0.0;  // as recorded (trial_end)
  int modules = 0;          // module runs
  int soft_errors = 0;
  int hard_faults = 0;
  std::string reason;   // the trial_end reason
  double wall_s = 0.0;  // real seconds it took
  double cpu_s = 0.0;   // CPU seconds of the thread that ran it (independent of the machine's load)
};

class TrialRig {
 public:
  // Throws std::runtime_error when the session cannot be opened.
  TrialRig(RigConfig config, simop::Subject subject, std::uint64_t seed);
  ~TrialRig();
  TrialRig(const TrialRig&) = delete;
  TrialRig& operator=(const TrialRig&) = delete;

  TrialResult run_trial(const TrialSpec& spec);
  void close();  // closes the session (also done by the destructor)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vap::study
