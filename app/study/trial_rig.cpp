#include "study/trial_rig.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <utility>

#include "behaviors/pick_behavior.hpp"
#include "session/recorder.hpp"
#include "sim/sim_world.hpp"
#include "station/trial_runner.hpp"
#include "study/rig_common.hpp"
#include "study/rig_joystick.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/teleop_config.hpp"
#include "vision/pipeline.hpp"
#include "vision/splitmix.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::study {
namespace {

// The station's tick: the camera's 30 Hz (thesis §6.1's RealSense stream),
// one frame of delay (the command of tick k uses the frame of tick k - 1, as
// the station's vision worker hands its result to the next loop tick), and
// the physics stepped three times under it (as pick_closed_loop_test).
constexpr double kRateHz = 30.0;
constexpr double kDt = 1.0 / kRateHz;
constexpr int kPhysicsSubsteps = 3;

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

vision::TabletopRenderer make_renderer(const sim::SceneProfile& profile) {
  vision::RenderOptions r = profile.render;
  r.noise = profile.noise;
  return vision::TabletopRenderer(r);
}

}  // namespace

// The lockstep rig: the world, renderer and pipeline stepped under the
// station's control loop and trial runner on one simulated clock; the shared
// RigRecording runs reset_arm() after a hard fault.
struct TrialRig::Impl {
  Impl(RigConfig c, simop::Subject subject, std::uint64_t seed);

  TrialResult run(const TrialSpec& spec);
  void begin(const TrialSpec& spec);
  void tick();
  void operate(teleop::Clock::time_point now);
  app::LinkSnapshot snapshot();
  void render_frame();
  void step_world();
  void reset_arm(double cost_s);
  void relay_scene();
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
  RigRecording recording;
  BranchRotation branches;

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
  bool soft_error_held = false;
};

namespace {

session::RecorderOptions recorder_options(const double& now_s, teleop::Clock::time_point epoch) {
  session::RecorderOptions o;
  o.clock = [&now_s, epoch] {
    return epoch + std::chrono::duration_cast<teleop::Clock::duration>(std::chrono::duration<double>(now_s));
  };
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
      runner(config.task, loop, rig_runner_options(config.profile), [this] { return clock(now_s); }),
      recorder(recorder_options(now_s, epoch)),
      op(subject, seed),
      recording(
          recorder, runner, [this] { return now_s; }, [this](double cost_s) { reset_arm(cost_s); }) {
  loop.set_link_up(true);
  branches.attach(runner);
  open_rig_session(recorder, config, subject.id, "vap-study lockstep rig (profile " + config.profile.name + ")");
  runner.set_recording(&recording);
}

// The reset move (a timed, perception-free move: the task files' reset cost
// R): the gripper opens through the control loop (so the loop's gripper state
// is the robot's again; what was held drops where it is) and the arm is
// carried back to the scene's imaging pose over cost_s. The operator's hands
// are off the stick meanwhile. With RestartScene::New the bin is then laid
// out again (relay_scene); else the scene stays as it is.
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
    world.set_arm_pose(sim::reset_move_pose(from, home, static_cast<double>(i) / ticks));
    step_world();
  }
  loop.set_autonomous(std::nullopt);
  // A finger stopped against an object's side rubs it on the way up. That is
  // the restart of the failed attempt, not a fault of the module that starts
  // next: the session notes it, and it is not charged to that module.
  for (const sim::Fault& f : world.take_faults()) {
    if (sim::is_hard_fault(f.kind)) recording.note_reset_fault(std::string(sim::to_string(f.kind)) + ": " + f.message);
  }
  if (config.restart_scene == RestartScene::New) relay_scene();
}

// The experimenter lays the bin out again while the arm is at the imaging
// pose (no simulated time: the reset's cost covers it), as between trials:
// the new scene's imaging pose (begin), both agents' memory of the old scene
// gone, and its first frame rendered for the next tick.
void TrialRig::Impl::relay_scene() {
  const int run = recording.task_run() + 1;
  const std::uint64_t seed = relaid_scene_seed(spec.scene_seed, run);
  world.reset(seed);
  home = world.arm_local();
  pipeline.clear_target();
  runner.forget_scene();
  op.new_scene();
  recording.note("scene laid out again for run " + std::to_string(run) + ": scene seed " + std::to_string(seed));
  render_frame();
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

// The operator's hands: the stick and buttons through the rig's joystick,
// clicks and E as on the station (apply_clicks_and_keys), on what the
// station's screen shows now.
void TrialRig::Impl::operate(teleop::Clock::time_point now) {
  StationScreen screen;
  screen.time_s = now_s;
  const vision::CameraIntrinsics& in = renderer.options().intrinsics;
  screen.image_size = cv::Size(in.width, in.height);
  if (frame) {
    screen.result = &frame->result;
    screen.colour = frame->colour;
  }
  screen.roll_rad = world.arm_pose().roll_rad;
  screen.control = loop.status();
  const simop::OperatorAction a = op.act(operator_view(screen, runner, recording));
  joystick.hold(a, now);
  apply_clicks_and_keys(
      a, runner, [this](cv::Point p) { pipeline.select_target(p); }, soft_error_held);
}

void TrialRig::Impl::tick() {
  const teleop::Clock::time_point now = clock(now_s);
  if (frame) runner.on_frame(frame->result, frame->depth, frame->stamp_s, clock(frame->stamp_s));
  operate(now);
  loop.step(now);
  runner.tick(snapshot());
  branches.choose(runner);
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
  recording.begin_trial();
  branches.begin(spec.branch_rotation);
  pipeline.clear_target();
  op.begin_trial(spec.practice);
  runner.set_plan(spec.plan, spec.info);
  runner.tick(snapshot());  // the runner sees the camera before the trial starts
  const std::string refusal = runner.start_trial();
  if (!refusal.empty()) throw std::runtime_error("trial rig: the trial did not start: " + refusal);
  branches.choose(runner);
  // The first module sees the scene's first frame at the next tick, as every
  // module started by a tick does.
  render_frame();
  step_world();
}

TrialResult TrialRig::Impl::run(const TrialSpec& s) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_s();
  begin(s);
  run_until_end(runner, config, recording, [this] { tick(); });
  return recording.result(wall_start, cpu_start);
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
