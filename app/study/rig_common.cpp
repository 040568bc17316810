#include "study/rig_common.hpp"

#include <time.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <utility>
#include <variant>

#include "behaviors/pick_runner.hpp"
#include "teleop/teleop_config.hpp"
#include "vision/splitmix.hpp"

namespace vap::study {
namespace {

// The HUD's target as the station shows it (behaviors::shown_target).
void hud_target(const vision::VisionResult& r, const app::TrialRunner& runner, simop::OperatorView& v) {
  const vision::DetectedObject* target = behaviors::shown_target(r, runner.pick_status());
  if (target == nullptr) return;
  v.target_px = target->centroid_px;
  v.target_grasp_deg = target->grasp_angle_deg;
}

std::string behavior_of(const planner::Task& task, const std::string& subtask) {
  for (const planner::Subtask& s : task.subtasks)
    if (s.id == subtask) return s.behavior;
  return {};
}

// The stream of re-laid scenes within a trial's seed (its frames' noise
// takes the seed's first streams, one per frame).
constexpr std::uint64_t kRelaidSceneStream = 0x52454c4149440000ULL;

}  // namespace

const char* to_string(RestartScene restart) { return restart == RestartScene::New ? "new" : "same"; }

std::uint64_t relaid_scene_seed(std::uint64_t scene_seed, int task_run) {
  return vision::split_seed(vision::split_seed(scene_seed, kRelaidSceneStream), static_cast<std::uint64_t>(task_run));
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

app::TrialRunnerOptions rig_runner_options(const sim::SceneProfile& profile) {
  app::TrialRunnerOptions o;
  o.pick.camera_offset_m = profile.world.camera_offset_m;  // the nominal mount (its error is the world's)
  o.pick.controller = teleop::TeleopConfig{}.arm;          // the station's default teleop configuration
  o.log_events = false;                                    // the session holds the events; rigs run side by side
  return o;
}

void open_rig_session(session::Recorder& recorder, const RigConfig& config, const std::string& subject_id,
                      const std::string& station_version) {
  namespace fs = std::filesystem;
  if (fs::exists(fs::path(config.session_dir) / session::kSessionFile) ||
      fs::exists(fs::path(config.session_dir) / session::kEventsFile)) {
    throw std::runtime_error("trial rig: " + config.session_dir + " already holds a session");
  }
  session::SessionInfo info;
  info.subject = subject_id;
  info.condition = config.condition;
  info.task_name = config.task.name;
  info.task_path = config.task_path;
  info.station_version = station_version;
  if (!recorder.open(config.session_dir, info)) {
    throw std::runtime_error("trial rig: cannot record to " + config.session_dir + ": " + recorder.status().error);
  }
}

simop::OperatorView operator_view(const StationScreen& screen, const app::TrialRunner& runner,
                                  const RigRecording& recording) {
  simop::OperatorView v;
  v.time_s = screen.time_s;
  v.image_size = screen.image_size;
  if (screen.result != nullptr) {
    v.colour = screen.colour;
    v.objects = screen.result->objects;
    v.centre_m = screen.result->distances.center_m;
    v.left_m = screen.result->distances.left_m;
    v.right_m = screen.result->distances.right_m;
    hud_target(*screen.result, runner, v);
  }
  const teleop::ControlStatus& c = screen.control;
  v.roll_rad = screen.roll_rad;
  v.yaw_proposal_rad = c.yaw_proposal_rad;
  v.mode = c.mode;
  v.gripper_closed = c.gripper == teleop::Gripper::kClosed;
  v.estop = c.estop;
  v.motion_held = c.last.zero_reasons != teleop::kZeroNone;
  const planner::ExecutiveState& s = runner.executive().state();
  if (s.phase == planner::Phase::Running && s.mode == planner::Mode::Manual && runner.view().can_report) {
    v.manual_behavior = runner.task().subtasks[static_cast<std::size_t>(s.subtask)].behavior;
  }
  v.module_attempt = recording.manual_starts();
  v.task_run = recording.task_run();
  v.failed_behavior = recording.failed_behavior();
  return v;
}

void apply_clicks_and_keys(const simop::OperatorAction& a, app::TrialRunner& runner,
                           const std::function<void(cv::Point)>& select, bool& soft_error_held) {
  if (a.click_px) {
    select(cv::Point(static_cast<int>(std::lround(a.click_px->x)), static_cast<int>(std::lround(a.click_px->y))));
    runner.set_target(*a.click_px);
  }
  if (a.soft_error && !soft_error_held) runner.report(planner::ModuleOutcome::SoftError);
  soft_error_held = a.soft_error;
}

void BranchRotation::attach(app::TrialRunner& runner) {
  runner.set_pass_through_chooser([this](const planner::Node&, const std::vector<int>& enabled) {
    if (rotation_ < 0) return -1;
    return static_cast<int>(static_cast<std::size_t>(rotation_ / 2 + crossings_++) % enabled.size());
  });
}

void BranchRotation::begin(int rotation) {
  rotation_ = rotation;
  runs_seen_ = 0;
  choices_ = 0;
  crossings_ = 0;
}

void BranchRotation::choose(app::TrialRunner& runner) {
  const planner::ExecutiveState& s = runner.executive().state();
  if (rotation_ < 0 || s.phase != planner::Phase::Running || s.module_runs == runs_seen_) return;
  runs_seen_ = s.module_runs;
  const std::size_t count = runner.executive().enabled_groups().size();
  if (count < 2) return;
  runner.choose_branch(static_cast<int>(static_cast<std::size_t>(rotation_ + choices_++) % count));
}

RigRecording::RigRecording(session::Recorder& recorder, const app::TrialRunner& runner, std::function<double()> now_s,
                           std::function<void(double)> reset_move)
    : recorder_(recorder), runner_(runner), now_s_(std::move(now_s)), reset_move_(std::move(reset_move)) {}

void RigRecording::begin_trial() {
  reset_pending_ = false;
  failure_cost_paid_ = 0.0;
  task_run_ = 1;
  failed_behavior_.clear();
  ended_.reset();
}

bool RigRecording::failed() const {
  const session::RecorderStatus st = recorder_.status();
  return st.failed || !st.open;
}

void RigRecording::record(const planner::ExecutiveEvent& event) {
  // thesis §6.2.1: after a hard fault "the entire process must be restarted":
  // the arm goes back to the imaging pose, taking the failure's cost, before
  // the next module starts (none when the fault ended the trial).
  if (std::exchange(reset_pending_, false) && !std::holds_alternative<planner::TrialEndEvent>(event)) {
    const double paid = runner_.executive().state().failure_cost;
    reset_move_(paid - failure_cost_paid_);
    failure_cost_paid_ = paid;
    ++task_run_;
  }
  if (const auto* end = std::get_if<planner::ModuleEndEvent>(&event)) {
    reset_pending_ = end->outcome == planner::ModuleOutcome::HardFault;
    if (reset_pending_) failed_behavior_ = behavior_of(runner_.task(), end->subtask);
  } else if (const auto* start = std::get_if<planner::ModuleStartEvent>(&event)) {
    if (start->mode == planner::Mode::Manual) ++manual_starts_;
  } else if (std::holds_alternative<planner::TrialStartEvent>(event)) {
    trial_start_s_ = now_s_();
  } else if (const auto* t = std::get_if<planner::TrialEndEvent>(&event)) {
    ended_ = *t;
    ended_s_ = now_s_();
  }
  recorder_.record(event);
  // Why the module failed (the runner's strip text): the session says it.
  if (reset_pending_) recorder_.note("hard fault: " + runner_.last_failure());
}

TrialResult RigRecording::result(std::chrono::steady_clock::time_point wall_start, double cpu_start) const {
  const planner::ExecutiveState& st = runner_.executive().state();
  TrialResult r;
  r.outcome = st.outcome.value_or(planner::TrialOutcome::Aborted);
  r.duration_s = ended_s_ - trial_start_s_;
  r.modules = st.module_runs;
  r.soft_errors = st.soft_errors;
  r.hard_faults = st.hard_faults;
  // The executive's reason, else (a fault without a way on) the runner's last failure.
  if (ended_ && !ended_->reason.empty()) {
    r.reason = ended_->reason;
  } else if (r.outcome != planner::TrialOutcome::Success) {
    r.reason = runner_.last_failure();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  r.cpu_s = thread_cpu_s() - cpu_start;
  return r;
}

void run_until_end(app::TrialRunner& runner, const RigConfig& config, const RigRecording& recording,
                   const std::function<void()>& tick) {
  while (runner.trial_running()) {
    if (config.stop != nullptr && config.stop->load()) {
      runner.abort_trial();
    } else if (recording.trial_elapsed_s() >= config.max_trial_s) {
      runner.stop_trial("trial timeout: " + std::to_string(config.max_trial_s) + " s of simulated time");
    } else {
      tick();
    }
  }
}

}  // namespace vap::study
