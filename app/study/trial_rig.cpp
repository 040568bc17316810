#include "study/trial_rig.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <utility>
#include <variant>

#include "behaviors/pick_behavior.hpp"
#include "session/recorder.hpp"
#include "sim/sim_world.hpp"
#include "station/trial_runner.hpp"
#include "study/rig_joystick.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/teleop_config.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"
#include "vision/splitmix.hpp"

namespace vap::study {
namespace {

// The station's tick: the camera's 30 Hz (thesis §6.1's RealSense stream),
// one frame of delay (the command of tick k uses the frame of tick k - 1, as
// the station's vision worker hands its result to the next loop tick), and
// the physics stepped three times under it (as pick_closed_loop_test).
constexpr double kRateHz = 30.0;
constexpr double kDt = 1.0 / kRateHz;
constexpr int kPhysicsSubsteps = 3;
constexpr double kPi = 3.14159265358979323846;
// The HUD's target when the pipeline tracks none: the object under the pick
// runner's target within this many pixels.
constexpr double kTargetGatePx = 40.0;


// The reset move's pose at fraction f of its time: up to the imaging height
// first (nothing is below the fingers' way up), then across and turning (at
// the imaging height nothing is in the way).
sim::ArmPose reset_pose(const sim::ArmPose& from, const sim::ArmPose& home, double f) {
  sim::ArmPose p = from;
  const double up = std::min(1.0, 2.0 * f);
  const double across = std::max(0.0, 2.0 * f - 1.0);
  p.z_m = from.z_m + (home.z_m - from.z_m) * up;
  p.x_m = from.x_m + (home.x_m - from.x_m) * across;
  p.y_m = from.y_m + (home.y_m - from.y_m) * across;
  p.roll_rad = from.roll_rad + std::remainder(home.roll_rad - from.roll_rad, 2.0 * kPi) * across;
  return p;
}

// What the control loop sends is what the simulated robot is given (the ROS
// link's arm/base twists and gripper command).
class WorldSink : public teleop::CommandSink {
 public:
  explicit WorldSink(sim::SimWorld& world) : world_(world) {}
  void send(const teleop::MotionCommand& c) override {
    world_.set_arm_command(c.arm);
    world_.set_base_command(c.base);
    const bool close = c.gripper == teleop::Gripper::kClosed;
    if (close != world_.gripper_closed()) world_.set_gripper(close);
  }

 private:
  sim::SimWorld& world_;
};

// CPU seconds of the calling thread: the rig's cost whatever else runs on
// the machine (vap-study runs rigs on worker threads).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

vision::TabletopRenderer make_renderer(const sim::SceneProfile& profile) {
  vision::RenderOptions r = profile.render;
  r.noise = profile.noise;
  return vision::TabletopRenderer(r);
}

}  // namespace

// The rig is the runner's recording (a TrialRecording like the station's
// SessionRecording): it sees the executive's events as they are recorded, so
// it runs the reset move between a hard fault's module_end and the next
// module_start, and it notes each manual module start for the operator's view.
struct TrialRig::Impl : app::TrialRecording {
  Impl(RigConfig c, simop::Subject subject, std::uint64_t seed);

  // TrialRecording
  void record(const planner::ExecutiveEvent& event) override;
  void estop(bool engaged, const std::string& source) override { recorder.estop(engaged, source); }
  void estop_resolved(int trial, const std::string& choice) override { recorder.estop_resolved(trial, choice); }
  void note(const std::string& text) override { recorder.note(text); }
  bool failed() const override {
    const session::RecorderStatus st = recorder.status();
    return st.failed || !st.open;
  }

  void open_session();
  TrialResult run(const TrialSpec& spec);
  void begin(const TrialSpec& spec);
  void tick();
  void operate(teleop::Clock::time_point now);
  simop::OperatorView view() const;
  void hud_target(simop::OperatorView& v) const;
  app::LinkSnapshot snapshot();
  void choose_branch();
  void render_frame();
  void step_world();
  void reset_arm(double cost_s);
  teleop::Clock::time_point clock(double t_s) const {
    return epoch + std::chrono::duration_cast<teleop::Clock::duration>(std::chrono::duration<double>(t_s));
  }

  RigConfig config;
  simop::Subject subject;
  const teleop::Clock::time_point epoch = teleop::Clock::now();  // simulated time 0
  double now_s = 0.0;                                            // simulated seconds since the rig was made
  vision::TabletopRenderer renderer;
  sim::SimWorld world;
  vision::VisionPipeline pipeline;
  RigJoystick joystick;
  WorldSink sink;
  teleop::ControlLoop loop;
  app::TrialRunner runner;
  session::Recorder recorder;
  simop::SimOperator op;

  struct Frame {  // the last tick's processed frame
    vision::VisionResult result;
    cv::Mat colour, depth;
    double stamp_s = 0.0;
  };
  std::optional<Frame> frame;
  std::uint64_t hard_faults = 0;  // the link's fault count: collisions and failed grasps
  std::string last_fault;

  // The running trial.
  TrialSpec spec;
  sim::ArmPose home;  // the imaging pose of the scene (base frame)
  std::uint64_t scene_frames = 0;
  bool reset_pending = false;  // a hard fault's module_end was recorded
  double failure_cost_paid = 0.0;
  int manual_starts = 0;
  int runs_seen = 0;  // executive module runs whose branch choice was made
  int branch_choices = 0;
  bool soft_error_held = false;
  double trial_start_s = 0.0;
  std::optional<planner::TrialEndEvent> ended;
  double ended_s = 0.0;
};

namespace {

session::RecorderOptions recorder_options(const double& now_s, teleop::Clock::time_point epoch) {
  session::RecorderOptions o;
  o.clock = [&now_s, epoch] {
    return epoch + std::chrono::duration_cast<teleop::Clock::duration>(std::chrono::duration<double>(now_s));
  };
  return o;
}

app::TrialRunnerOptions runner_options(const sim::SceneProfile& profile) {
  app::TrialRunnerOptions o;
  o.pick.camera_offset_m = profile.world.camera_offset_m;  // the nominal mount (its error is the world's)
  o.pick.controller = teleop::TeleopConfig{}.arm;          // the station's default teleop configuration
  o.log_events = false;  // the session holds the events; rigs run side by side
  return o;
}

}  // namespace

TrialRig::Impl::Impl(RigConfig c, simop::Subject s, std::uint64_t seed)
    : config(std::move(c)),
      subject(std::move(s)),
      renderer(make_renderer(config.profile)),
      world(config.profile.world),
      sink(world),
      loop(teleop::TeleopConfig{}.loop, joystick, sink),
      runner(config.task, loop, runner_options(config.profile), [this] { return clock(now_s); }),
      recorder(recorder_options(now_s, epoch)),
      op(subject, seed) {
  loop.set_link_up(true);
  open_session();
  runner.set_recording(this);
}

void TrialRig::Impl::open_session() {
  namespace fs = std::filesystem;
  if (fs::exists(fs::path(config.session_dir) / session::kSessionFile) ||
      fs::exists(fs::path(config.session_dir) / session::kEventsFile)) {
    throw std::runtime_error("trial rig: " + config.session_dir + " already holds a session");
  }
  session::SessionInfo info;
  info.subject = subject.id;
  info.condition = config.condition;
  info.task_name = config.task.name;
  info.task_path = config.task_path;
  info.station_version = "vap-study lockstep rig (profile " + config.profile.name + ")";
  if (!recorder.open(config.session_dir, info)) {
    throw std::runtime_error("trial rig: cannot record to " + config.session_dir + ": " + recorder.status().error);
  }
}

void TrialRig::Impl::record(const planner::ExecutiveEvent& event) {
  // thesis §6.2.1: after a hard fault "the entire process must be restarted":
  // the arm goes back to the imaging pose, taking the failure's cost, before
  // the next module starts (none when the fault ended the trial).
  if (std::exchange(reset_pending, false) && !std::holds_alternative<planner::TrialEndEvent>(event)) {
    const double paid = runner.executive().state().failure_cost;
    reset_arm(paid - failure_cost_paid);
    failure_cost_paid = paid;
  }
  if (const auto* end = std::get_if<planner::ModuleEndEvent>(&event)) {
    reset_pending = end->outcome == planner::ModuleOutcome::HardFault;
  } else if (const auto* start = std::get_if<planner::ModuleStartEvent>(&event)) {
    if (start->mode == planner::Mode::Manual) ++manual_starts;
  } else if (std::holds_alternative<planner::TrialStartEvent>(event)) {
    trial_start_s = now_s;
  } else if (const auto* t = std::get_if<planner::TrialEndEvent>(&event)) {
    ended = *t;
    ended_s = now_s;
  }
  recorder.record(event);
  // Why the module failed (the runner's strip text): the session says it.
  if (reset_pending) recorder.note("hard fault: " + runner.last_failure());
}

// The reset move (a timed, perception-free move: the task files' reset cost
// R): the gripper opens through the control loop (so the loop's gripper state
// is the robot's again; what was held drops where it is) and the arm is
// carried back to the scene's imaging pose over cost_s. The scene stays as it
// is. The operator's hands are off the stick meanwhile.
void TrialRig::Impl::reset_arm(double cost_s) {
  const int ticks = std::max(1, static_cast<int>(std::lround(cost_s * kRateHz)));
  const sim::ArmPose from = world.arm_local();
  teleop::AutonomousCommand open;
  open.gripper = teleop::Gripper::kOpen;
  for (int i = 1; i <= ticks; ++i) {
    const teleop::Clock::time_point now = clock(now_s);
    joystick.release(now);
    open.vision_stamp = now;
    loop.set_autonomous(open);
    loop.step(now);
    world.zero_commands();
    world.set_arm_pose(reset_pose(from, home, static_cast<double>(i) / ticks));
    step_world();
  }
  loop.set_autonomous(std::nullopt);
  // A finger stopped against an object's side rubs it on the way up. That is
  // the restart of the failed attempt, not a fault of the module that starts
  // next: the session notes it, and it is not charged to that module.
  for (const sim::Fault& f : world.take_faults()) {
    if (sim::is_hard_fault(f.kind)) recorder.note("during the reset move: " + std::string(sim::to_string(f.kind)) + ": " + f.message);
  }
}

void TrialRig::Impl::step_world() {
  for (int i = 0; i < kPhysicsSubsteps; ++i) world.step(kDt / kPhysicsSubsteps);
  now_s += kDt;
}

void TrialRig::Impl::render_frame() {
  const sim::CameraView v = world.camera_view();
  vision::TabletopFrame f = renderer.render(v.scene, v.camera, vision::split_seed(spec.scene_seed, scene_frames++));
  Frame out;
  out.result = pipeline.process(f.color, f.depth);
  out.colour = std::move(f.color);
  out.depth = std::move(f.depth);
  out.stamp_s = now_s;
  frame = std::move(out);
}

app::LinkSnapshot TrialRig::Impl::snapshot() {
  for (const sim::Fault& f : world.take_faults()) {
    if (!sim::is_hard_fault(f.kind)) continue;  // clamps are advice, as on robot/faults
    ++hard_faults;
    last_fault = std::string(sim::to_string(f.kind)) + ": " + f.message;
  }
  app::LinkSnapshot s;
  s.link_up = true;
  s.camera = renderer.options().intrinsics;
  s.robot_faults = hard_faults;
  s.last_fault = last_fault;
  const sim::ArmPose pose = world.arm_pose();  // arm/pose: the TCP in the world frame
  s.robot_roll = pose.roll_rad;
  s.arm_pose = behaviors::ArmPoseSample{pose.x_m, pose.y_m, pose.z_m, pose.roll_rad};
  return s;
}

// The HUD's target (StationController::update_hud): the object the pipeline
// tracks; while it tracks none (the robot selected the object itself), the
// object under the pick runner's target, which the operator watched it choose.
void TrialRig::Impl::hud_target(simop::OperatorView& v) const {
  const vision::VisionResult& r = frame->result;
  const vision::DetectedObject* target = r.tracked_object();
  if (target == nullptr && !(r.target && !r.target->track.lost)) {
    const auto pick = runner.pick_status();
    if (!pick || !pick->target_px) return;
    double best = kTargetGatePx;
    for (const vision::DetectedObject& o : r.objects) {
      const double d = cv::norm(o.centroid_px - *pick->target_px);
      if (d < best) {
        best = d;
        target = &o;
      }
    }
  }
  if (target == nullptr) return;
  v.target_px = target->centroid_px;
  v.target_grasp_deg = target->grasp_angle_deg;
}

// What the station's screen shows (StationController::update_hud and the
// task strip): the frame with the object boxes, the target, the distance
// read-outs, the roll dial, the yaw proposal, mode, gripper and e-stop, and
// which manual module is asked for.
simop::OperatorView TrialRig::Impl::view() const {
  simop::OperatorView v;
  v.time_s = now_s;
  const vision::CameraIntrinsics& in = renderer.options().intrinsics;
  v.image_size = cv::Size(in.width, in.height);
  if (frame) {
    v.colour = frame->colour;
    v.objects = frame->result.objects;
    v.centre_m = frame->result.distances.center_m;
    v.left_m = frame->result.distances.left_m;
    v.right_m = frame->result.distances.right_m;
    hud_target(v);
  }
  const teleop::ControlStatus c = loop.status();
  v.roll_rad = world.arm_pose().roll_rad;
  v.yaw_proposal_rad = c.yaw_proposal_rad;
  v.mode = c.mode;
  v.gripper_closed = c.gripper == teleop::Gripper::kClosed;
  v.estop = c.estop;
  v.motion_held = c.last.zero_reasons != teleop::kZeroNone;
  const planner::ExecutiveState& s = runner.executive().state();
  if (s.phase == planner::Phase::Running && s.mode == planner::Mode::Manual && runner.view().can_report) {
    v.manual_behavior = config.task.subtasks[static_cast<std::size_t>(s.subtask)].behavior;
  }
  v.module_attempt = manual_starts;
  return v;
}

// The operator's hands: the stick and buttons through the rig's joystick, a
// click through the HUD's selection path (the pipeline's tracker, then the
// runner's target, as StationController does), E through the task strip's
// soft-error report (a key press: its edge).
void TrialRig::Impl::operate(teleop::Clock::time_point now) {
  const simop::OperatorAction a = op.act(view());
  joystick.hold(a, now);
  if (a.click_px) {
    pipeline.select_target(
        cv::Point(static_cast<int>(std::lround(a.click_px->x)), static_cast<int>(std::lround(a.click_px->y))));
    runner.set_target(*a.click_px);
  }
  if (a.soft_error && !soft_error_held) runner.report(planner::ModuleOutcome::SoftError);
  soft_error_held = a.soft_error;
}

// At a module node with several enabled groups the k-th choice of the trial
// takes (branch_rotation + k) % count (TrialSpec), made as the module starts.
void TrialRig::Impl::choose_branch() {
  const planner::ExecutiveState& s = runner.executive().state();
  if (spec.branch_rotation < 0 || s.phase != planner::Phase::Running || s.module_runs == runs_seen) return;
  runs_seen = s.module_runs;
  const std::size_t count = runner.executive().enabled_groups().size();
  if (count < 2) return;
  runner.choose_branch(static_cast<int>(static_cast<std::size_t>(spec.branch_rotation + branch_choices++) % count));
}

void TrialRig::Impl::tick() {
  const teleop::Clock::time_point now = clock(now_s);
  if (frame) runner.on_frame(frame->result, frame->depth, frame->stamp_s, clock(frame->stamp_s));
  operate(now);
  loop.step(now);
  runner.tick(snapshot());
  choose_branch();
  render_frame();
  step_world();
}

// A new scene (scene_seed) with the arm in its imaging pose, the pipeline's
// tracker cleared, the first frame rendered; the plan set and the trial started.
void TrialRig::Impl::begin(const TrialSpec& s) {
  spec = s;
  world.reset(spec.scene_seed);
  home = world.arm_local();
  scene_frames = 0;
  reset_pending = false;
  failure_cost_paid = 0.0;
  runs_seen = 0;
  branch_choices = 0;
  ended.reset();
  pipeline.clear_target();
  op.begin_trial(spec.practice);
  runner.set_plan(spec.plan, spec.info);
  runner.tick(snapshot());  // the runner sees the camera before the trial starts
  const std::string refusal = runner.start_trial();
  if (!refusal.empty()) throw std::runtime_error("trial rig: the trial did not start: " + refusal);
  choose_branch();
  // The first module sees the scene's first frame at the next tick, as every
  // module started by a tick does.
  render_frame();
  step_world();
}

TrialResult TrialRig::Impl::run(const TrialSpec& s) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_s();
  begin(s);
  while (runner.trial_running()) {
    if (config.stop != nullptr && config.stop->load()) {
      runner.abort_trial();
    } else if (now_s - trial_start_s >= config.max_trial_s) {
      runner.stop_trial("trial timeout: " + std::to_string(config.max_trial_s) + " s of simulated time");
    } else {
      tick();
    }
  }
  const planner::ExecutiveState& st = runner.executive().state();
  TrialResult r;
  r.outcome = st.outcome.value_or(planner::TrialOutcome::Aborted);
  r.duration_s = ended_s - trial_start_s;
  r.modules = st.module_runs;
  r.soft_errors = st.soft_errors;
  r.hard_faults = st.hard_faults;
  // The executive's reason, else (a fault without a way on) the runner's last failure.
  if (ended && !ended->reason.empty()) {
    r.reason = ended->reason;
  } else if (r.outcome != planner::TrialOutcome::Success) {
    r.reason = runner.last_failure();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  r.cpu_s = thread_cpu_s() - cpu_start;
  return r;
}

TrialRig::TrialRig(RigConfig config, simop::Subject subject, std::uint64_t seed)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(subject), seed)) {}

TrialRig::~TrialRig() { close(); }

TrialResult TrialRig::run_trial(const TrialSpec& spec) { return impl_->run(spec); }

void TrialRig::close() {
  if (!impl_) return;
  impl_->runner.set_recording(nullptr);
  impl_->recorder.close();
}

}  // namespace vap::study
