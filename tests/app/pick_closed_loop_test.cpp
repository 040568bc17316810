// Closed loop without ROS: the simulated world, the vision pipeline on
// its rendered (noisy) camera frames, the pick behaviour and the arm controller
// at 30 Hz with one frame of delay (the command of tick k uses the frame
// rendered at tick k - 1), the arm pose reported as arm/pose would be. A scene
// counts when the world reports the object held after the lift. Scenes run on two worker threads.
//
// PickClosedLoop: the whole pick (PickGoal::kFullPick), also as the station
// runs it (LoopPick: a PickRunner on a real ControlLoop, stepped on a simulated
// clock) through an e-stop, paused and resumed. PickSubtasks: the five
// bin-picking subtasks one goal at a time, in both
// orders the task graph allows for height and yaw, with a "manual" module in
// between (the test drives the arm as an operator would), the operator's
// object selection (set_target), and unit tests of each goal on synthetic
// vision results. Both use the same harness (SimPick).
//
// To look at one scene: app_tests --gtest_also_run_disabled_tests
//   --gtest_filter=PickClosedLoop.DISABLED_Debug with VAP_PICK_SEED=<n>,
//   VAP_PICK_CLUTTERED=1 for a cluttered one, VAP_PICK_TRACE=1 to print every step.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "behaviors/pick_behavior.hpp"
#include "behaviors/pick_runner.hpp"
#include "sim/sim_world.hpp"
#include "teleop/control_loop.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap {
namespace {

using behaviors::AutonomousStep;
using behaviors::PickGoal;
using behaviors::PickPhase;

constexpr double kRateHz = 30.0;
constexpr int kPhysicsSubsteps = 3;      // 90 Hz physics under the 30 Hz loop
constexpr double kMaxSceneTimeS = 35.0;  // beyond the behaviour's own total timeout
constexpr int kWorkers = 2;

// `sum` plus the displacement of `twist` held for dt_s (what the robot was
// sent), per axis as ControlStatus::arm_travel counts it.
teleop::Twist travel(const teleop::Twist& twist, double dt_s, teleop::Twist sum = {}) {
  return teleop::add_travel(sum, twist, dt_s);
}

// One simulated scene in closed loop: world, pipeline, behaviour, and the tick
// counter that goals and manual modules share. Here the harness is the
// station's control loop: what it commands is what the robot is sent, so each
// step is given the travel of the commands since the previous one.
class SimPick {
 public:
  // levels: the cluttered generator's bound on piles (vision::SceneOptions).
  SimPick(std::uint64_t seed, bool cluttered, const vision::TabletopRenderer& renderer,
          int levels = vision::SceneOptions{}.clutter_max_levels)
      : config_(make_config(seed, cluttered, levels)), world_(config_), renderer_(renderer), pick_(pick_config()) {}

  // Runs `goal` (begin(goal), then a behaviour step per tick) until it is done
  // or failed, or max_s of simulated time passed. Returns its last step.
  AutonomousStep run_goal(PickGoal goal, double max_s = kMaxSceneTimeS) {
    pick_.begin(goal);
    return run(max_s);
  }
  // Steps whatever the behaviour runs (without a begin(): the full pick).
  AutonomousStep run(double max_s = kMaxSceneTimeS) {
    AutonomousStep s;
    const int end = k_ + static_cast<int>(std::lround(max_s * kRateHz));
    for (; k_ < end; ++k_) {
      const double now = k_ / kRateHz;
      if (previous_) {
        s = pick_.step(*previous_, previous_depth_, now, std::exchange(sent_, {}), arm_pose());
        command(s.arm, s.gripper == teleop::Gripper::kClosed);
        trace(s, now);
        if (s.phase == PickPhase::kDone || s.phase == PickPhase::kFailed) {
          time_s_ = now;
          return s;  // the same tick's frame is the next goal's first (no time passes)
        }
      }
      advance();
    }
    s.failure = "harness timeout in " + std::string(behaviors::to_string(s.phase));
    return s;
  }
  // A manual module: the operator's arm twist (camera frame) for duration_s;
  // the behaviour only observes the frames.
  void drive(const teleop::Twist& arm, double duration_s) {
    const int end = k_ + static_cast<int>(std::lround(duration_s * kRateHz));
    for (; k_ < end; ++k_) {
      if (previous_) pick_.observe(*previous_, previous_depth_);
      command(arm, closed_);
      advance();
    }
    command({}, closed_);
  }
  // Renders and processes one frame so that the behaviour has one to look at.
  void look() {
    next_tick();
    pick_.observe(*previous_, previous_depth_);
  }
  // The robot's arm twist (camera frame) and gripper until the next command.
  void command(const teleop::Twist& arm, bool gripper_closed) {
    world_.set_arm_command(arm);
    arm_ = arm;
    set_gripper(gripper_closed);
  }
  // For a driver of its own (LoopPick): the frame of the last tick, and the
  // next tick (renders it, integrates the world under the current command).
  const std::optional<vision::VisionResult>& frame() const { return previous_; }
  const cv::Mat& frame_depth() const { return previous_depth_; }
  int tick() const { return k_; }
  void next_tick() {
    advance();
    ++k_;
  }

  // Where the centre of world object `id`'s top (1-based) is in the image now.
  cv::Point2d project(int id) const {
    const vision::CameraPose cam = world_.camera_pose();
    const vision::CameraIntrinsics& in = renderer_.options().intrinsics;
    const vision::TabletopObject& o = world_.scene().objects.at(static_cast<std::size_t>(id - 1));
    const double dx = o.x_m - cam.x_m, dy = o.y_m - cam.y_m, z = cam.z_m - o.height_m;
    const double xc = dx * std::cos(cam.roll_rad) + dy * std::sin(cam.roll_rad);
    const double yc = dx * std::sin(cam.roll_rad) - dy * std::cos(cam.roll_rad);
    return {in.cx + in.fx * xc / z, in.cy + in.fy * yc / z};
  }
  // The world object (1-based id) whose top centre projects nearest to image_px.
  int object_at(cv::Point2d image_px) const {
    int best_id = -1;
    double best = std::numeric_limits<double>::infinity();
    const auto& objects = world_.scene().objects;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      if (objects[i].distractor) continue;
      const double d = cv::norm(project(static_cast<int>(i) + 1) - image_px);
      if (d < best) {
        best = d;
        best_id = static_cast<int>(i) + 1;
      }
    }
    return best_id;
  }
  // The object the behaviour targets now (from its last centroid), -1 = none.
  int target_object() const {
    const std::optional<cv::Point2d> px = pick_.target_px();
    return px ? object_at(*px) : -1;
  }

  sim::SimWorld& world() { return world_; }
  const sim::SimWorld& world() const { return world_; }
  // The TCP pose as the robot reports it on arm/pose (world frame).
  behaviors::ArmPoseSample arm_pose() const {
    const sim::ArmPose p = world_.arm_pose();
    return {p.x_m, p.y_m, p.z_m, p.roll_rad};
  }
  behaviors::PickBehavior& pick() { return pick_; }
  const vision::VisionResult* last_vision() const { return previous_ ? &*previous_ : nullptr; }
  double time_s() const { return time_s_; }
  int frames() const { return frames_; }
  double render_ms() const { return render_ms_; }
  double vision_ms() const { return vision_ms_; }
  const std::string& grasp_reason() const { return grasp_reason_; }
  bool held() const { return world_.held_object() > 0; }

 private:
  static sim::SimConfig make_config(std::uint64_t seed, bool cluttered, int levels) {
    sim::SimConfig c;
    c.seed = seed;
    c.cluttered = cluttered;
    c.scene_options.clutter_max_levels = levels;
    return c;
  }
  behaviors::PickBehaviorConfig pick_config() const {
    behaviors::PickBehaviorConfig p;
    p.intrinsics = renderer_.options().intrinsics;
    p.camera_offset_m = config_.camera_offset_m;
    return p;
  }
  void set_gripper(bool want_closed) {
    if (want_closed == closed_) return;
    const sim::GraspResult g = world_.set_gripper(want_closed);
    if (want_closed && !g.success) grasp_reason_ = "grasp failed: " + g.reason;
    closed_ = want_closed;
  }
  // Renders tick k_'s frame (the next step's input) and integrates the world.
  void advance() {
    const double dt = 1.0 / kRateHz;
    const sim::CameraView view = world_.camera_view();
    const auto t0 = std::chrono::steady_clock::now();
    const vision::TabletopFrame frame = renderer_.render(view.scene, view.camera, static_cast<std::uint64_t>(k_) + 1);
    const auto t1 = std::chrono::steady_clock::now();
    previous_ = pipeline_.process(frame.color, frame.depth);
    render_ms_ += std::chrono::duration<double, std::milli>(t1 - t0).count();
    vision_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    ++frames_;
    previous_depth_ = frame.depth;
    for (int i = 0; i < kPhysicsSubsteps; ++i) world_.step(dt / kPhysicsSubsteps);
    sent_ = travel(arm_, dt, sent_);
    time_s_ = k_ * dt;
  }
  void trace(const AutonomousStep& s, double now) const {
    if (std::getenv("VAP_PICK_TRACE") == nullptr) return;
    std::printf("  t=%.2f %-10s %-7s objs=%zu e=(%.4f %.4f %.4f %.1fdeg) dr=%d%s%s", now,
                behaviors::to_string(pick_.goal()), behaviors::to_string(s.phase), previous_->objects.size(),
                s.error.ex, s.error.ey, s.error.ez, s.error.eroll * 57.29578, s.dead_reckoning ? 1 : 0,
                s.note.empty() ? "" : " note: ", s.note.c_str());
    for (const auto& o : previous_->objects)
      std::printf(" (%.0f,%.0f a%.0f)", o.centroid_px.x, o.centroid_px.y, o.grasp_angle_deg);
    std::printf("\n");
  }

  sim::SimConfig config_;
  sim::SimWorld world_;
  const vision::TabletopRenderer& renderer_;
  vision::VisionPipeline pipeline_;
  behaviors::PickBehavior pick_;
  int k_ = 0;
  std::optional<vision::VisionResult> previous_;  // the frame of the last tick
  cv::Mat previous_depth_;
  bool closed_ = false;
  teleop::Twist arm_;   // the current arm command
  teleop::Twist sent_;  // its travel since the last behaviour step
  std::string grasp_reason_;
  double time_s_ = 0.0;
  int frames_ = 0;
  double render_ms_ = 0.0, vision_ms_ = 0.0;  // totals
};

// A joystick plugged in and at rest, its state as fresh as the caller's clock
// (safety zeroes autonomy without a live joystick, and after a stop until the
// stick has been seen centred).
class RestingJoystick : public teleop::JoystickInput {
 public:
  void set_now(teleop::Clock::time_point now) { now_ = now; }
  teleop::JoystickState state() const override {
    teleop::JoystickState s;
    s.connected = true;
    s.device_name = "resting test joystick";
    s.connection = 1;
    s.stamp = now_;
    return s;
  }
  std::vector<teleop::ButtonEvent> take_events() override { return {}; }

 private:
  teleop::Clock::time_point now_ = teleop::Clock::now();
};

// What the control loop sends is what the simulated robot does.
class WorldSink : public teleop::CommandSink {
 public:
  explicit WorldSink(SimPick& scene) : scene_(scene) {}
  void send(const teleop::MotionCommand& c) override { scene_.command(c.arm, c.gripper == teleop::Gripper::kClosed); }

 private:
  SimPick& scene_;
};

// The full pick as the station runs it: a PickRunner on a real ControlLoop
// (safety, e-stop, re-arm, sent travel), both stepped by the harness at 30 Hz
// on a simulated clock. Per tick: the runner gets the last tick's frame, the
// loop ticks (its command drives the world), the world renders the next frame
// and moves.
class LoopPick {
 public:
  LoopPick(std::uint64_t seed, const vision::TabletopRenderer& renderer)
      : scene_(seed, false, renderer),
        sink_(scene_),
        loop_(teleop::ControlLoopConfig{}, joystick_, sink_),
        runner_(scene_.pick().config(), loop_, PickGoal::kFullPick) {
    loop_.set_link_up(true);
  }

  // Ticks until done() holds, at most max_s of simulated time; returns done().
  bool run_until(const std::function<bool()>& done, double max_s) {
    for (int i = static_cast<int>(std::lround(max_s * kRateHz)); i > 0 && !done(); --i) tick();
    return done();
  }
  void run_for(double seconds) {
    run_until([] { return false; }, seconds);
  }

  SimPick& scene() { return scene_; }
  teleop::ControlLoop& loop() { return loop_; }
  behaviors::PickRunner& runner() { return runner_; }
  behaviors::PickRunnerStatus status() const { return runner_.status(); }
  double arm_z_m() const { return scene_.world().arm_pose().z_m; }

 private:
  teleop::Clock::time_point clock(int k) const {
    return start_ + std::chrono::duration_cast<teleop::Clock::duration>(std::chrono::duration<double>(k / kRateHz));
  }
  void tick() {
    const int k = scene_.tick();
    runner_.set_arm_pose(scene_.arm_pose());
    if (scene_.frame()) runner_.on_frame(*scene_.frame(), scene_.frame_depth(), k / kRateHz, clock(k - 1));
    joystick_.set_now(clock(k));
    loop_.step(clock(k));
    scene_.next_tick();  // renders frame k
  }

  SimPick scene_;
  RestingJoystick joystick_;
  WorldSink sink_;
  teleop::ControlLoop loop_;
  behaviors::PickRunner runner_;
  const teleop::Clock::time_point start_ = teleop::Clock::now();
};

struct SceneOutcome {
  std::uint64_t seed = 0;
  bool held = false;  // what the scene's check says (held, and by the scenario's rules)
  PickPhase phase = PickPhase::kSelect;
  double time_s = 0.0;
  std::string reason;  // behaviour failure, grasp failure, or why not held
  std::uint64_t collisions = 0;
  int frames = 0;
  double render_ms = 0.0, vision_ms = 0.0;  // totals
};

// A scenario drives one scene and says whether it succeeded (the world holds
// the right object after the last goal); `reason` explains a miss.
using Scenario = std::function<bool(SimPick& scene, std::string& reason)>;

// Goals one after the other, each begun when the previous one is done.
bool run_goals(SimPick& scene, const std::vector<PickGoal>& goals, std::string& reason) {
  for (const PickGoal g : goals) {
    const AutonomousStep s = scene.run_goal(g);
    if (s.phase != PickPhase::kDone) {
      reason = std::string(behaviors::to_string(g)) + ": " + (s.failure.empty() ? "not done" : s.failure);
      return false;
    }
  }
  return true;
}

// The whole pick in one autonomous run, as PickClosedLoop runs it.
bool full_pick(SimPick& scene, std::string& reason) {
  const AutonomousStep s = scene.run();
  reason = s.failure;
  return s.phase == PickPhase::kDone;
}

SceneOutcome run_scene(std::uint64_t seed, bool cluttered, const vision::TabletopRenderer& renderer,
                       const Scenario& scenario) {
  SimPick scene(seed, cluttered, renderer);
  SceneOutcome out;
  out.seed = seed;
  std::string reason;
  const bool ok = scenario(scene, reason);
  out.phase = scene.pick().phase();
  out.time_s = scene.time_s();
  out.held = ok && scene.held();
  out.collisions = scene.world().fault_counts().collisions;
  out.frames = scene.frames();
  out.render_ms = scene.render_ms();
  out.vision_ms = scene.vision_ms();
  out.reason = reason;
  if (!out.held) {
    if (!scene.grasp_reason().empty()) out.reason += (out.reason.empty() ? "" : "; ") + scene.grasp_reason();
    if (out.reason.empty()) out.reason = "not held";
  }
  return out;
}

// Runs seeds first .. first + count - 1 on two worker threads (each scene has
// its own world, pipeline and behaviour; the renderer is const and shared),
// prints one line per scene in seed order and returns the outcomes.
std::vector<SceneOutcome> run_scenes(const char* name, bool cluttered, int count, const Scenario& scenario,
                                     std::uint64_t first = 1) {
  const vision::TabletopRenderer renderer;  // default noise, as the simulated robot's camera
  std::vector<SceneOutcome> outcomes(static_cast<std::size_t>(count));
  std::atomic<int> next{0};
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < count; i = next++)
      outcomes[static_cast<std::size_t>(i)] =
          run_scene(first + static_cast<std::uint64_t>(i), cluttered, renderer, scenario);
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::min(kWorkers, count); ++t) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const char* mode = cluttered ? "cluttered  " : "uncluttered";
  int held = 0;
  for (const SceneOutcome& o : outcomes) {
    held += o.held ? 1 : 0;
    std::printf(
        "[%s %s] seed %2llu: %-4s phase %-7s t=%5.2f s collisions %llu (render %.1f, vision %.1f ms/frame) %s\n", name,
        mode, static_cast<unsigned long long>(o.seed), o.held ? "HELD" : "miss", behaviors::to_string(o.phase),
        o.time_s, static_cast<unsigned long long>(o.collisions), o.render_ms / std::max(1, o.frames),
        o.vision_ms / std::max(1, o.frames), o.reason.c_str());
  }
  std::printf("[%s %s] held %d of %d (%.1f s wall)\n", name, mode, held, count, wall);
  std::fflush(stdout);
  return outcomes;
}

int count_held(const std::vector<SceneOutcome>& outcomes) {
  return static_cast<int>(
      std::count_if(outcomes.begin(), outcomes.end(), [](const SceneOutcome& o) { return o.held; }));
}

// One scene, to look at: VAP_PICK_SEED (any 64-bit seed, e.g. a study's
// scene derive_seed(1, 2, j)), VAP_PICK_CLUTTERED=1, VAP_PICK_TRACE=1.
TEST(PickClosedLoop, DISABLED_Debug) {
  const char* seed = std::getenv("VAP_PICK_SEED");
  run_scenes("pick", std::getenv("VAP_PICK_CLUTTERED") != nullptr, 1, full_pick,
             seed ? std::strtoull(seed, nullptr, 10) : 1);
}

TEST(PickClosedLoop, GraspsAndLiftsOnAtLeast18Of20UnclutteredScenes) {
  const int held = count_held(run_scenes("pick", false, 20, full_pick));
  EXPECT_GE(held, 18);
}

// An e-stop during the lift: the zeroed lift moves nothing, so the goal is not
// "done" while stopped (it dead reckons what was sent, not what it asked for),
// nor does it time out while paused; after the reset and the operator's resume
// it lifts the rest of the way and holds the object.
TEST(PickClosedLoop, EstopDuringTheLiftIsNotDoneUntilResumedThenHolds) {
  const vision::TabletopRenderer renderer;
  LoopPick p(1, renderer);
  ASSERT_TRUE(
      p.run_until([&] { return p.status().phase == PickPhase::kLift || p.status().finished(); }, kMaxSceneTimeS));
  ASSERT_EQ(p.status().phase, PickPhase::kLift) << p.status().failure;
  const double lift_start_z = p.arm_z_m();
  p.run_for(1 / kRateHz);  // the first lift command goes out
  p.loop().engage_estop();
  p.run_for(1 / kRateHz);  // the tick that was under way
  const double stopped_z = p.arm_z_m();
  EXPECT_LT(stopped_z - lift_start_z, 0.02);  // stopped early in the 5 cm lift
  p.run_for(2.0);                             // not paused yet: the goal sees the zeroed commands only
  EXPECT_EQ(p.status().phase, PickPhase::kLift) << p.status().failure;
  p.runner().pause();
  p.run_for(p.scene().pick().config().phase_timeout_s);  // the lift phase is now longer than its timeout
  const behaviors::PickRunnerStatus paused = p.status();
  EXPECT_EQ(paused.phase, PickPhase::kLift) << paused.failure;
  EXPECT_TRUE(paused.running);
  EXPECT_TRUE(paused.paused);
  EXPECT_NEAR(p.arm_z_m(), stopped_z, 1e-6);
  EXPECT_TRUE(p.scene().held());

  ASSERT_TRUE(p.loop().reset_estop());
  ASSERT_TRUE(p.loop().resume());
  p.runner().resume();
  ASSERT_TRUE(p.run_until([&] { return p.status().finished(); }, 5.0));
  EXPECT_EQ(p.status().phase, PickPhase::kDone) << p.status().failure;
  EXPECT_TRUE(p.scene().held());
  EXPECT_NEAR(p.arm_z_m() - lift_start_z, p.scene().pick().config().lift_m, 0.008);
  EXPECT_FALSE(p.loop().status().autonomous);  // handed back at the end
}

// An e-stop during the centring, held longer than the phase timeout with the
// runner paused (as the trial runner does): no step, no timeout, no failure;
// after the reset and resume the pick goes on from there and completes.
TEST(PickClosedLoop, PausedEstopLongerThanThePhaseTimeoutWhileCentringThenCompletes) {
  const vision::TabletopRenderer renderer;
  LoopPick p(2, renderer);
  ASSERT_TRUE(p.run_until([&] { return p.status().phase != PickPhase::kSelect; }, 5.0));
  ASSERT_EQ(p.status().phase, PickPhase::kCentre) << p.status().failure;
  p.run_for(2 / kRateHz);
  ASSERT_EQ(p.status().phase, PickPhase::kCentre);
  p.loop().engage_estop();
  p.runner().pause();
  const std::uint64_t steps = p.status().steps;
  p.run_for(p.scene().pick().config().phase_timeout_s + 2.0);
  const behaviors::PickRunnerStatus paused = p.status();
  EXPECT_EQ(paused.phase, PickPhase::kCentre);
  EXPECT_EQ(paused.failure, "");
  EXPECT_TRUE(paused.paused);
  EXPECT_EQ(paused.steps, steps);             // frames while paused are observed, not stepped
  EXPECT_TRUE(p.loop().status().autonomous);  // the stick does not drive under a paused goal

  ASSERT_TRUE(p.loop().reset_estop());
  ASSERT_TRUE(p.loop().resume());
  p.runner().resume();
  ASSERT_TRUE(p.run_until([&] { return p.status().finished(); }, kMaxSceneTimeS));
  EXPECT_EQ(p.status().phase, PickPhase::kDone) << p.status().failure;
  EXPECT_TRUE(p.scene().held());
}

// Cluttered scenes hold covered objects, distractors and neighbours in the
// fingers' way, so fewer are picked: 6 of these 20 seeds with the nearest
// object chosen and its support read under the fingers, 9 with the top of the
// pile ranked first, the support read around the mask and the close-up
// re-check, 11 with the support read per direction in a thin band around the
// mask (a stacked target's grasp height; the floor leaves room for small
// changes), 17 on the scenes with towers; 13 since piles stand at most two
// objects high (the scenes changed: seed 8's close-up read its box across
// either side, the roll estimate flipped by 110 degrees from frame to frame
// and the descent never finished, until such jumps were refused). But every
// miss must say
// why: the behaviour failed for a reason it detected (a blocked descent, a
// collision foreseen close up, the target lost, no depth), or it finished and
// the world refused the grasp (the reason the simulator gives). Never by a timeout (stuck without knowing why,
// e.g. a phase that never saw its criterion), never by running on until the
// harness gives up, and never as a "done" that holds nothing unexplained.
TEST(PickClosedLoop, ClutteredScenesFailOnlyForNamedReasons) {
  const std::vector<SceneOutcome> outcomes = run_scenes("pick", true, 20, full_pick);
  RecordProperty("cluttered_held_of_20", count_held(outcomes));
  EXPECT_GE(count_held(outcomes), 9);
  const std::vector<std::string> detected = {"descent blocked ", "descent would collide: ", "target lost while ",
                                             "no depth for the descent"};
  for (const SceneOutcome& o : outcomes) {
    if (o.held) continue;
    SCOPED_TRACE("seed " + std::to_string(o.seed) + ": " + o.reason);
    if (o.phase == PickPhase::kDone) {  // the behaviour finished: the world must say what went wrong
      EXPECT_EQ(o.reason.rfind("grasp failed: ", 0), 0u);
      continue;
    }
    EXPECT_EQ(o.phase, PickPhase::kFailed);
    EXPECT_TRUE(std::any_of(detected.begin(), detected.end(),
                            [&](const std::string& prefix) { return o.reason.rfind(prefix, 0) == 0; }));
  }
}

// The height goal on a scene, checked against the simulator's ground truth:
// where the fingertips stopped against the grasp height (the middle of the
// side: bottom + thickness / 2) of the object the behaviour targets.
struct HeightCheck {
  bool done = false;
  std::string failure;
  int target = -1;           // world object id (1-based)
  double bottom_m = 0.0;     // what it truly stands on (0: the table)
  double tcp_error_m = 0.0;  // fingertips minus its grasp height
  double thickness_m = 0.0;  // as the behaviour measured it
};
HeightCheck descend_and_check(std::uint64_t seed, bool cluttered,
                              int levels = vision::SceneOptions{}.clutter_max_levels) {
  const vision::TabletopRenderer renderer;
  SimPick scene(seed, cluttered, renderer, levels);
  HeightCheck c;
  const AutonomousStep s = scene.run_goal(PickGoal::kDescend);
  c.done = s.phase == PickPhase::kDone;
  c.failure = s.failure;
  c.target = scene.target_object();
  if (c.target > 0) {
    c.bottom_m = scene.world().object_bottom_m(c.target);
    c.tcp_error_m = scene.arm_pose().z_m - scene.world().grasp_height_m(c.target);
  }
  c.thickness_m = scene.pick().object_height_m().value_or(0.0);
  std::printf("[pick height] %s seed %2llu: %s target %d on %.4f m, thickness %.4f m, fingertips %+.4f m off %s\n",
              cluttered ? "cluttered" : "uncluttered", static_cast<unsigned long long>(seed), c.done ? "done" : "FAIL",
              c.target, c.bottom_m, c.thickness_m, c.tcp_error_m, c.failure.c_str());
  std::fflush(stdout);
  return c;
}

// To look at the heights: VAP_PICK_CLUTTERED=1 for the cluttered profile.
TEST(PickClosedLoop, DISABLED_HeightTable) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed)
    descend_and_check(seed, std::getenv("VAP_PICK_CLUTTERED") != nullptr);
}

// The two scenes below were generated before the cluttered generator bounded
// its piles: with that bound at 8 levels, the draws give the same scenes.
constexpr int kTowers = 8;

// Cluttered seed 2 (with towers): the target stands on another object (3.6 cm high) of
// which only a sliver shows beside it (152 of the ~8,700 ring samples); read
// as the table, the grasp went 1.8 cm too low. The fingertips must stop
// within the simulator's grasp height tolerance of the middle of its side.
TEST(PickClosedLoop, ClutteredSeed2StackedTargetIsGraspedAtTheMiddleOfItsSide) {
  const HeightCheck c = descend_and_check(2, true, kTowers);
  ASSERT_TRUE(c.done) << c.failure;
  EXPECT_GT(c.bottom_m, 0.02);  // the premise: stacked
  EXPECT_LT(std::abs(c.tcp_error_m), sim::SimConfig{}.height_tolerance_m);
}

// Cluttered seed 17 (with towers): object 6 (7.2 cm thick) stands on object 3 (4.2 cm
// high) and touches object 5, whose top (9.9 cm) is lower than its own
// (11.4 cm). In the band around the mask the neighbour's top looked like the
// support in 11 of 72 directions: the thickness was read as 1.5 cm and the
// fingertips stopped 3.2 cm above the middle of its side (the selector now
// prefers another object; here the operator selects this one). From the
// imaging pose the camera sees past the object's edge that faces the
// camera's axis to what is under it (object 3), where no neighbour can be:
// the thickness must put the grasp height within the simulator's tolerance.
TEST(PickClosedLoop, ClutteredSeed17ObjectBesideALowerNeighbourHasItsOwnThickness) {
  const vision::TabletopRenderer renderer;
  SimPick scene(17, true, renderer, kTowers);
  constexpr int kObject = 6;
  const sim::SimWorld& w = scene.world();
  const double top = w.scene().objects.at(kObject - 1).height_m, bottom = w.object_bottom_m(kObject);
  ASSERT_GT(bottom, 0.02);                              // the premise: stacked,
  ASSERT_LT(w.scene().objects.at(4).height_m, top);     // beside object 5, lower than its top
  ASSERT_GT(w.scene().objects.at(4).height_m, bottom);  // and higher than its support
  scene.look();
  scene.pick().set_target(scene.project(kObject));
  ASSERT_EQ(scene.target_object(), kObject);
  scene.run_goal(PickGoal::kDescend);  // the thickness is fixed when the descent starts
  ASSERT_TRUE(scene.pick().object_height_m());
  EXPECT_LT(std::abs(*scene.pick().object_height_m() - (top - bottom)) / 2.0, sim::SimConfig{}.height_tolerance_m)
      << "thickness " << *scene.pick().object_height_m() << " m, true " << top - bottom << " m";
}

// ---------------------------------------------------------------------------
// Subtasks one at a time in closed loop.

// (a) The graph's "rotate, then lower" branch, all autonomous.
TEST(PickSubtasks, SelectCentreAlignDescendGraspOnAtLeast9Of10) {
  const int held = count_held(run_scenes("goals s-c-a-d-g", false, 10, [](SimPick& scene, std::string& reason) {
    return run_goals(scene,
                     {PickGoal::kSelect, PickGoal::kCentre, PickGoal::kAlign, PickGoal::kDescend, PickGoal::kGraspLift},
                     reason);
  }));
  EXPECT_GE(held, 9);
}

// (b) "Lower, then rotate".
TEST(PickSubtasks, SelectCentreDescendAlignGraspOnAtLeast9Of10) {
  const int held = count_held(run_scenes("goals s-c-d-a-g", false, 10, [](SimPick& scene, std::string& reason) {
    return run_goals(scene,
                     {PickGoal::kSelect, PickGoal::kCentre, PickGoal::kDescend, PickGoal::kAlign, PickGoal::kGraspLift},
                     reason);
  }));
  EXPECT_GE(held, 9);
}

// (c) A manual module between selection and XY: the operator moves the arm by
// 4 cm (odd seeds: driven with the stick over 0.5 s, the behaviour observing
// the frames; even seeds: 3 cm at once, as after frames the behaviour missed).
// The centre goal must go on with the selected object: the held one.
TEST(PickSubtasks, ManualMoveBetweenSelectionAndCentringKeepsTheSelectedObject) {
  const int held = count_held(run_scenes("manual move", false, 6, [](SimPick& scene, std::string& reason) {
    if (!run_goals(scene, {PickGoal::kSelect}, reason)) return false;
    const int selected = scene.target_object();
    if (scene.world().seed() % 2 == 1) {
      teleop::Twist t;
      t.vx = 0.06;  // 3 cm right and 2 cm up the image: 3.6 cm
      t.vy = -0.04;
      scene.drive(t, 0.5);
    } else {
      sim::ArmPose p = scene.world().arm_local();
      p.x_m += 0.03;
      scene.world().set_arm_pose(p);
      scene.look();
    }
    if (!run_goals(scene, {PickGoal::kCentre, PickGoal::kAlign, PickGoal::kDescend, PickGoal::kGraspLift}, reason))
      return false;
    if (scene.world().held_object() != selected) {
      reason = "held " + std::to_string(scene.world().held_object()) + ", selected " + std::to_string(selected);
      return false;
    }
    return true;
  }));
  EXPECT_GE(held, 5);
}

// (d) The operator clicks an object that is not the nearest to the image
// centre (the autonomous selector's choice): that one is picked.
TEST(PickSubtasks, OperatorSelectionIsTheObjectPicked) {
  const int held = count_held(run_scenes("set_target", false, 6, [](SimPick& scene, std::string& reason) {
    scene.look();
    const vision::VisionResult* v = scene.last_vision();
    const cv::Point2d centre(320.0, 240.0);
    std::vector<const vision::DetectedObject*> objects;
    for (const auto& o : v->objects)
      if (o.bbox.x > 20 && o.bbox.y > 20 && o.bbox.br().x < 620 && o.bbox.br().y < 460) objects.push_back(&o);
    if (objects.size() < 2) {
      reason = "fewer than two whole objects in view";
      return false;
    }
    std::sort(objects.begin(), objects.end(), [&](const auto* a, const auto* b) {
      return cv::norm(a->centroid_px - centre) < cv::norm(b->centroid_px - centre);
    });
    const int nearest = scene.object_at(objects[0]->centroid_px);
    const cv::Point2d click = objects[1]->centroid_px + cv::Point2d(4.0, -3.0);
    const int clicked = scene.object_at(scene.pick().set_target(click));
    if (clicked == nearest || clicked < 0) {
      reason = "test set-up: clicked object is the nearest";
      return false;
    }
    if (!run_goals(scene, {PickGoal::kCentre, PickGoal::kAlign, PickGoal::kDescend, PickGoal::kGraspLift}, reason))
      return false;
    if (scene.world().held_object() != clicked) {
      reason = "held " + std::to_string(scene.world().held_object()) + ", clicked " + std::to_string(clicked);
      return false;
    }
    return true;
  }));
  EXPECT_GE(held, 5);
}

// (e) The operator's height, then the robot's grasp (a plan with the height
// manual and the grasp autonomous): the operator lowered the open fingers
// beside the selected object 1.5 cm above its grasp height and 6 mm off its
// centre (beyond the simulator's 1 cm height tolerance, as a person judging
// depth by eye does), after (odd seeds) the robot centred and aligned, so it
// knows the object's thickness, or (even seeds) without the robot having
// measured anything of it but the operator's click. The robot's grasp brings
// the fingers to the grasp height before closing and holds the object; one
// that closed where the operator left them missed with "wrong height".
TEST(PickSubtasks, TheGraspAfterTheOperatorsHeightLowersToTheGraspHeightFirst) {
  const int held = count_held(run_scenes("operator height", false, 6, [](SimPick& scene, std::string& reason) {
    if (!run_goals(scene, {PickGoal::kSelect, PickGoal::kCentre, PickGoal::kAlign}, reason)) return false;
    const int selected = scene.target_object();
    sim::ArmPose p = scene.world().arm_local();
    p.z_m = scene.world().grasp_height_m(selected) + 0.015;
    p.x_m += 0.006;
    scene.world().set_arm_pose(p);
    scene.look();
    if (scene.world().seed() % 2 == 0) {
      const std::optional<cv::Point2d> followed = scene.pick().target_px();
      if (!followed) {
        reason = "test set-up: the target was not followed down";
        return false;
      }
      scene.pick().set_target(*followed);  // a target, no thickness known
      if (scene.pick().object_height_m()) {
        reason = "test set-up: the thickness is still known";
        return false;
      }
    }
    if (!run_goals(scene, {PickGoal::kGraspLift}, reason)) return false;
    if (scene.world().held_object() != selected) {
      reason = "held " + std::to_string(scene.world().held_object()) + ", selected " + std::to_string(selected);
      return false;
    }
    return true;
  }));
  EXPECT_GE(held, 5);
}

// ---------------------------------------------------------------------------
// Unit tests of the goals on synthetic vision results: a 640x480 depth frame
// of a table plane_m away with one box-shaped object (top top_m away).

struct Synthetic {
  vision::VisionResult vision;
  cv::Mat depth;
};

behaviors::PickBehaviorConfig unit_config() {
  behaviors::PickBehaviorConfig c;  // default intrinsics: 640x480, fx 615, centre (320, 240)
  c.phase_timeout_s = 2.0;
  c.max_lost_frames = 5;
  c.select_frames = 1;  // one frame decides (the selection's look over frames has tests of its own)
  return c;
}

struct SynthObject {
  cv::Point2d px;
  double angle_deg = 0.0;
};

Synthetic frame(std::vector<SynthObject> objects, double plane_m = 0.5, double top_m = 0.47) {
  Synthetic s;
  s.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(plane_m * 1000.0));
  s.vision.labels = cv::Mat(480, 640, CV_32SC1, cv::Scalar(0));
  s.vision.distances.plane_m = plane_m;
  int id = 0;
  for (const SynthObject& o : objects) {
    vision::DetectedObject d;
    d.id = ++id;
    d.centroid_px = o.px;
    d.grasp_angle_deg = o.angle_deg;
    d.bbox = cv::Rect(static_cast<int>(o.px.x) - 20, static_cast<int>(o.px.y) - 20, 40, 40);
    s.depth(d.bbox & cv::Rect(0, 0, 640, 480)).setTo(cv::Scalar(top_m * 1000.0));
    s.vision.labels(d.bbox & cv::Rect(0, 0, 640, 480)).setTo(cv::Scalar(id));
    s.vision.objects.push_back(d);
  }
  return s;
}

// Something seen in depth only (a neighbour that segmentation did not
// report, a support under the object): its top depth_m from the camera.
void add_block(Synthetic& s, const cv::Rect& box, double depth_m, bool under_objects = false) {
  cv::Mat top = s.depth(box).clone();
  s.depth(box).setTo(cv::Scalar(depth_m * 1000.0));
  if (under_objects) top.copyTo(s.depth(box), s.vision.labels(box) > 0);  // the objects stay on top
}

constexpr double kDt = 1.0 / 30.0;

TEST(PickSubtasks, GoalForBehaviorNamesTheFiveSubtasks) {
  EXPECT_EQ(behaviors::goal_for_behavior("object_selection"), PickGoal::kSelect);
  EXPECT_EQ(behaviors::goal_for_behavior("xy_positioning"), PickGoal::kCentre);
  EXPECT_EQ(behaviors::goal_for_behavior("yaw_rotation"), PickGoal::kAlign);
  EXPECT_EQ(behaviors::goal_for_behavior("height"), PickGoal::kDescend);
  EXPECT_EQ(behaviors::goal_for_behavior("grasp_lift"), PickGoal::kGraspLift);
  EXPECT_FALSE(behaviors::goal_for_behavior("full_pick"));
  EXPECT_FALSE(behaviors::goal_for_behavior(""));
  EXPECT_FALSE(behaviors::goal_for_behavior("Height"));
  EXPECT_STREQ(behaviors::to_string(PickGoal::kGraspLift), "grasp_lift");
  EXPECT_STREQ(behaviors::to_string(PickGoal::kFullPick), "full_pick");
}

TEST(PickSubtasks, SelectIsDoneOnTheFrameThatChoosesTheNearestObject) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic f = frame({{{500, 400}}, {{350, 250}, 30.0}});
  const AutonomousStep s = pick.step(f.vision, f.depth, 0.0, {});
  EXPECT_EQ(s.phase, PickPhase::kDone);
  ASSERT_TRUE(s.start_tracking_at);
  EXPECT_EQ(*s.start_tracking_at, cv::Point(350, 250));
  ASSERT_TRUE(pick.target_px());
  EXPECT_EQ(*pick.target_px(), cv::Point2d(350, 250));
  EXPECT_EQ(s.arm.vx, 0.0);
  // Finished: no motion until the next begin().
  EXPECT_EQ(pick.step(f.vision, f.depth, kDt, {}).phase, PickPhase::kDone);
}

// A hard fault restarts the task with the scene as it was: the robot's next
// selection passes over the object its last run failed on (it would fail
// the same way again, run after run), and takes it again only when nothing
// else is there. A manual selection is not remembered.
TEST(PickSubtasks, AfterAFailedRunTheNextSelectionPassesOverItsObject) {
  behaviors::PickBehavior pick(unit_config());
  const Synthetic two = frame({{{500, 400}}, {{350, 250}, 30.0}});
  const auto select = [&](const Synthetic& f) {
    pick.begin(PickGoal::kSelect);
    EXPECT_EQ(pick.step(f.vision, f.depth, 0.0, {}).phase, PickPhase::kDone);
    return *pick.target_px();
  };
  EXPECT_EQ(select(two), cv::Point2d(350, 250));
  EXPECT_EQ(select(two), cv::Point2d(350, 250));  // nothing failed: the same rule, the same choice
  pick.note_run_failed();
  EXPECT_EQ(select(two), cv::Point2d(500, 400));
  pick.note_run_failed();  // both failed: the nearest again
  EXPECT_EQ(select(two), cv::Point2d(350, 250));
  const Synthetic one = frame({{{350, 250}, 30.0}});
  EXPECT_EQ(select(one), cv::Point2d(350, 250));  // alone, it is chosen
  pick.reset();                                   // a new trial forgets
  pick.note_run_failed();                         // nothing selected since: nothing to remember
  EXPECT_EQ(select(two), cv::Point2d(350, 250));
}

TEST(PickSubtasks, SelectWithoutObjectsTimesOut) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic f = frame({});
  AutonomousStep s;
  for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(f.vision, f.depth, i * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kFailed);
  EXPECT_EQ(s.failure, "timeout in select");
}

TEST(PickSubtasks, CentreMovesTowardsTheTargetAndIsDoneWhenCentred) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic off = frame({{{400, 240}, 30.0}});
  ASSERT_EQ(pick.step(off.vision, off.depth, 0.0, {}).phase, PickPhase::kDone);
  pick.begin(PickGoal::kCentre);
  AutonomousStep s = pick.step(off.vision, off.depth, kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kCentre);
  EXPECT_GT(s.arm.vx, 0.0);  // the target is right of the centre
  EXPECT_EQ(s.arm.wz, 0.0);  // no rotation in the XY goal
  EXPECT_EQ(s.gripper, teleop::Gripper::kOpen);
  const Synthetic there = frame({{{321, 240}, 30.0}});  // 0.8 mm off
  s = pick.step(there.vision, there.depth, 2 * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.arm.vx, 0.0);
}

TEST(PickSubtasks, CentreFailsOnTimeoutAndOnTargetLost) {
  {
    behaviors::PickBehavior pick(unit_config());
    const Synthetic off = frame({{{400, 240}}});
    pick.begin(PickGoal::kCentre);  // no selection: it selects itself and says so
    AutonomousStep s = pick.step(off.vision, off.depth, 0.0, {});
    EXPECT_EQ(s.phase, PickPhase::kCentre);
    EXPECT_NE(s.note.find("no target"), std::string::npos) << s.note;
    for (int i = 1; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(off.vision, off.depth, i * kDt, {});
    EXPECT_EQ(s.phase, PickPhase::kFailed);  // the synthetic target never moves
    EXPECT_EQ(s.failure, "timeout in centre");
  }
  {
    behaviors::PickBehavior pick(unit_config());
    const Synthetic off = frame({{{400, 240}}});
    pick.begin(PickGoal::kSelect);
    pick.step(off.vision, off.depth, 0.0, {});
    pick.begin(PickGoal::kCentre);
    const Synthetic gone = frame({{{100, 100}}});  // only an object beyond the gates
    AutonomousStep s;
    int steps = 0;
    for (; steps < 30 && s.phase != PickPhase::kFailed; ++steps)
      s = pick.step(gone.vision, gone.depth, (steps + 1) * kDt, {});
    EXPECT_EQ(s.phase, PickPhase::kFailed);
    EXPECT_EQ(s.failure, "target lost while centre");
    EXPECT_EQ(steps, unit_config().max_lost_frames + 1);
  }
  {
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kDescend);  // nothing to select
    const Synthetic none = frame({});
    AutonomousStep s;
    for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(none.vision, none.depth, i * kDt, {});
    EXPECT_EQ(s.phase, PickPhase::kFailed);
    EXPECT_EQ(s.failure, "no target: run object selection first (no object to select)");
  }
}

// While the arm centres, a detection of the target's size near where it is
// expected but at another height above the table is another object (in a
// pile, a piece of the table-level clutter 72 px from a tall target took it
// over): the target counts as unseen, and is found again where it is.
TEST(PickSubtasks, CentreDoesNotFollowADetectionAtAnotherHeight) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic target = frame({{{400, 240}}}, 0.5, 0.44);  // 6 cm tall
  ASSERT_EQ(pick.step(target.vision, target.depth, 0.0, {}).phase, PickPhase::kDone);
  pick.begin(PickGoal::kCentre);
  ASSERT_EQ(pick.step(target.vision, target.depth, kDt, {}).phase, PickPhase::kCentre);
  const Synthetic low = frame({{{440, 240}}}, 0.5, 0.497);  // 3 mm tall, 40 px away
  pick.step(low.vision, low.depth, 2 * kDt, {});
  ASSERT_TRUE(pick.target_px());
  EXPECT_EQ(*pick.target_px(), cv::Point2d(400, 240));
  const Synthetic again = frame({{{398, 240}}}, 0.5, 0.44);
  EXPECT_EQ(pick.step(again.vision, again.depth, 3 * kDt, {}).phase, PickPhase::kCentre);
  EXPECT_EQ(*pick.target_px(), cv::Point2d(398, 240));
}

TEST(PickSubtasks, AlignRotatesAndIsDoneWhenAligned) {
  behaviors::PickBehavior pick(unit_config());
  pick.set_target({320, 240});  // nothing seen yet: the point itself
  pick.begin(PickGoal::kAlign);
  const Synthetic turned = frame({{{322, 241}, 30.0}});
  AutonomousStep s = pick.step(turned.vision, turned.depth, 0.0, {});
  EXPECT_EQ(s.phase, PickPhase::kAlign);
  EXPECT_LT(s.arm.wz, 0.0);                                // eroll = -30°
  const Synthetic aligned = frame({{{322, 241}, 179.0}});  // 1° off 180°
  s = pick.step(aligned.vision, aligned.depth, kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDone);
  // Timeout: the angle never changes.
  pick.begin(PickGoal::kAlign);
  for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i)
    s = pick.step(turned.vision, turned.depth, (i + 2) * kDt, {});
  EXPECT_EQ(s.failure, "timeout in align");
}

// A 3 cm thick object, centred and aligned, selected from high up; then the
// height goal runs until it descends. Returns the steps taken.
int select_and_start_descent(behaviors::PickBehavior& pick) {
  pick.begin(PickGoal::kSelect);
  const Synthetic high = frame({{{320, 240}, 0.0}}, 0.5, 0.47);
  EXPECT_EQ(pick.step(high.vision, high.depth, 0.0, {}).phase, PickPhase::kDone);
  pick.begin(PickGoal::kDescend);
  AutonomousStep s;
  int i = 1;
  for (; i < 10 && s.phase != PickPhase::kDescend; ++i) s = pick.step(high.vision, high.depth, i * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDescend);
  return i;
}

TEST(PickSubtasks, DescendMeasuresTheHeightHighUpAndIsDoneAtTheGraspHeight) {
  behaviors::PickBehavior pick(unit_config());
  int i = select_and_start_descent(pick);
  ASSERT_EQ(pick.phase(), PickPhase::kDescend);
  AutonomousStep s;
  ASSERT_TRUE(pick.object_height_m());
  EXPECT_NEAR(*pick.object_height_m(), 0.03, 0.002);
  const Synthetic mid = frame({{{320, 240}, 0.0}}, 0.235, 0.205);  // 2 cm above the grasp height
  s = pick.step(mid.vision, mid.depth, i++ * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDescend);
  EXPECT_NEAR(s.error.ez, 0.02, 0.002);
  EXPECT_GT(s.arm.vz, 0.0);  // down
  // At the grasp height the camera is 0.20 - 0.015 m above the top.
  const Synthetic low = frame({{{320, 240}, 0.0}}, 0.215, 0.185);
  s = pick.step(low.vision, low.depth, i * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.gripper, teleop::Gripper::kOpen);
}

// Top of the pile first: the object nearest the centre has a taller block
// beside its mask (not under a finger, not under the palm), so the free one
// is chosen; without the block the nearest is.
TEST(PickSubtasks, SelectPrefersAnObjectOnTopOfThePile) {
  Synthetic f = frame({{{340, 240}}, {{450, 300}}});  // tops 0.47 m away: 3 cm tall
  for (const bool block : {false, true}) {
    if (block) add_block(f, cv::Rect(330, 200, 20, 12), 0.45);  // 5 cm tall, 8 px above the first's mask
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kSelect);
    ASSERT_EQ(pick.step(f.vision, f.depth, 0.0, {}).phase, PickPhase::kDone);
    EXPECT_EQ(*pick.target_px(), block ? cv::Point2d(450, 300) : cv::Point2d(340, 240));
  }
}

// The selection looks at select_frames frames with the arm still, and a
// candidate whose grasp angle wanders between them (a piece of a pile that
// the segmentation cuts differently every frame) is passed over for one that
// stays put, though it is nearer the centre; steady, the nearer one is taken.
TEST(PickSubtasks, SelectLooksAtSeveralFramesAndPassesOverADetectionWhoseAngleWanders) {
  behaviors::PickBehaviorConfig config = unit_config();
  config.select_frames = 5;
  for (const bool wanders : {false, true}) {
    behaviors::PickBehavior pick(config);
    pick.begin(PickGoal::kSelect);
    AutonomousStep s;
    for (int i = 0; i < config.select_frames; ++i) {
      const double angle = wanders && i % 2 == 1 ? 40.0 : 10.0;  // 30° apart: more than select_angle_rad
      const Synthetic f = frame({{{340, 240}, angle}, {{450, 300}, 0.0}});
      s = pick.step(f.vision, f.depth, i * kDt, {});
      if (i + 1 < config.select_frames) {
        EXPECT_EQ(s.phase, PickPhase::kSelect) << "frame " << i;
        EXPECT_EQ(s.arm.vx, 0.0);
        EXPECT_FALSE(pick.target_px());
      }
    }
    ASSERT_EQ(s.phase, PickPhase::kDone);
    EXPECT_EQ(*pick.target_px(), wanders ? cv::Point2d(450, 300) : cv::Point2d(340, 240)) << wanders;
  }
}

// When no candidate leaves the fingers room, the one least in the way is
// taken (the close-up re-check decides), not the nearest: here a 5 cm block
// under a finger of the nearer object (3.5 cm above its grasp height) and a
// 2 cm one under a finger of the farther (0.5 cm above it).
TEST(PickSubtasks, WithoutRoomTheSelectionTakesTheObjectLeastInTheWay) {
  Synthetic f = frame({{{330, 240}, 0.0}, {{330, 380}, 0.0}});  // 3 cm tall, grasp height 1.5 cm
  add_block(f, cv::Rect(388, 230, 20, 20), 0.45);               // 65 px right of the first: its finger
  add_block(f, cv::Rect(388, 370, 20, 20), 0.48);
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  ASSERT_EQ(pick.step(f.vision, f.depth, 0.0, {}).phase, PickPhase::kDone);
  EXPECT_EQ(*pick.target_px(), cv::Point2d(330, 380));
  // Without the second block, the farther object has room and is taken for that.
  Synthetic g = frame({{{330, 240}, 0.0}, {{330, 380}, 0.0}});
  add_block(g, cv::Rect(388, 230, 20, 20), 0.48);
  behaviors::PickBehavior again(unit_config());
  again.begin(PickGoal::kSelect);
  ASSERT_EQ(again.step(g.vision, g.depth, 0.0, {}).phase, PickPhase::kDone);
  EXPECT_EQ(*again.target_px(), cv::Point2d(330, 380));
}

// A stacked object: a 3 cm box on a 3 cm support that sticks out all round.
// Its thickness is the box's, not the height of its top above the table.
TEST(PickSubtasks, TheThicknessOfAStackedObjectExcludesItsSupport) {
  Synthetic high = frame({{{320, 240}, 0.0}}, 0.5, 0.44);     // top 6 cm above the table
  add_block(high, cv::Rect(270, 190, 100, 100), 0.47, true);  // the support's top: 3 cm
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  ASSERT_EQ(pick.step(high.vision, high.depth, 0.0, {}).phase, PickPhase::kDone);
  pick.begin(PickGoal::kDescend);
  AutonomousStep s;
  for (int i = 1; i < 10 && s.phase != PickPhase::kDescend; ++i) s = pick.step(high.vision, high.depth, i * kDt, {});
  ASSERT_EQ(s.phase, PickPhase::kDescend);
  ASSERT_TRUE(pick.object_height_m());
  EXPECT_NEAR(*pick.object_height_m(), 0.03, 0.003);
}

// Close up, a neighbour under a finger that the view from high up did not
// show: the descent stops before touching it and says so.
TEST(PickSubtasks, TheDescentRechecksTheFingersCloseUpAndStopsBeforeACollision) {
  behaviors::PickBehavior pick(unit_config());
  int i = select_and_start_descent(pick);
  ASSERT_EQ(pick.phase(), PickPhase::kDescend);
  AutonomousStep s;
  // The camera 0.235 m above the table: a finger, 5 cm right of the axis, is
  // seen about 145 px right of the centre; the neighbour there is 3.5 cm tall,
  // 2 cm above the grasp height (1.5 cm).
  Synthetic close = frame({{{320, 240}, 0.0}}, 0.235, 0.205);
  add_block(close, cv::Rect(440, 215, 50, 50), 0.20);
  s = pick.step(close.vision, close.depth, i * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kFailed);
  EXPECT_EQ(s.failure.rfind("descent would collide: finger", 0), 0u) << s.failure;
  EXPECT_TRUE(s.arm.is_zero());
  // Without the neighbour the same close-up frame goes on down.
  pick.begin(PickGoal::kDescend);
  const Synthetic clear = frame({{{320, 240}, 0.0}}, 0.235, 0.205);
  for (int k = 0; k < 3; ++k) s = pick.step(clear.vision, clear.depth, (i + 1 + k) * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kDescend) << s.failure;
  EXPECT_GT(s.arm.vz, 0.0);
}

// The option to try another candidate (off by default): the full pick that
// finds no room close up selects the next object instead of failing.
TEST(PickSubtasks, WithRetriesARejectedCandidateMakesTheFullPickSelectAnother) {
  behaviors::PickBehaviorConfig config = unit_config();
  config.max_candidate_retries = 1;
  behaviors::PickBehavior pick(config);
  const Synthetic high = frame({{{320, 240}, 0.0}, {{500, 300}, 0.0}}, 0.5, 0.47);
  AutonomousStep s;
  int i = 0;
  for (; i < 10 && s.phase != PickPhase::kDescend; ++i) s = pick.step(high.vision, high.depth, i * kDt, {});
  ASSERT_EQ(s.phase, PickPhase::kDescend);
  ASSERT_EQ(*pick.target_px(), cv::Point2d(320, 240));
  Synthetic close = frame({{{320, 240}, 0.0}, {{560, 400}, 0.0}}, 0.235, 0.205);
  add_block(close, cv::Rect(440, 215, 50, 50), 0.20);  // under the first one's right finger
  s = pick.step(close.vision, close.depth, i++ * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kSelect) << s.failure;
  EXPECT_TRUE(s.arm.is_zero());
  s = pick.step(close.vision, close.depth, i++ * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kCentre) << s.failure;
  EXPECT_NE(s.note.find("candidate rejected"), std::string::npos) << s.note;
  EXPECT_EQ(*pick.target_px(), cv::Point2d(560, 400));
}

// With the arm pose, the displacement is measured: the lift is done when the
// arm has risen lift_m, whatever was sent (a lagging or blocked arm).
TEST(PickSubtasks, TheArmPoseReplacesTheSentTravelInDeadReckoning) {
  const Synthetic f = frame({});
  for (const bool arm_moves : {true, false}) {
    SCOPED_TRACE(arm_moves ? "the pose rises, nothing is sent" : "1 cm sent per step, the pose stays");
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kGraspLift);
    behaviors::ArmPoseSample pose{0.1, -0.05, 0.03, 1.0};
    AutonomousStep s;
    double t = 0.0;
    for (; s.phase != PickPhase::kLift && t < 1.0; t += kDt) s = pick.step(f.vision, f.depth, t, {}, pose);
    ASSERT_EQ(s.phase, PickPhase::kLift);
    teleop::Twist up_1cm;
    up_1cm.vz = -0.01;
    for (int i = 0; i < 5; ++i, t += kDt) {
      if (arm_moves) pose.z_m += 0.01;
      s = pick.step(f.vision, f.depth, t, arm_moves ? teleop::Twist{} : up_1cm, pose);
    }
    EXPECT_EQ(s.phase, arm_moves ? PickPhase::kDone : PickPhase::kLift);
  }
}

TEST(PickSubtasks, GraspLiftClosesWaitsLiftsAndKeepsTheGripperClosed) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kGraspLift);  // needs no target
  const Synthetic f = frame({});
  AutonomousStep s = pick.step(f.vision, f.depth, 0.0, {});
  EXPECT_EQ(s.phase, PickPhase::kClose);
  EXPECT_EQ(s.gripper, teleop::Gripper::kClosed);
  EXPECT_EQ(s.arm.vz, 0.0);
  double t = 0.0;
  while (s.phase == PickPhase::kClose && t < 1.0) s = pick.step(f.vision, f.depth, t += kDt, travel(s.arm, kDt));
  EXPECT_EQ(s.phase, PickPhase::kLift);
  EXPECT_NEAR(t, unit_config().close_wait_s, 1.5 * kDt);
  int lift_steps = 0;
  for (; s.phase == PickPhase::kLift && lift_steps < 300; ++lift_steps) {
    s = pick.step(f.vision, f.depth, t += kDt, travel(s.arm, kDt));
    if (s.phase == PickPhase::kLift) {
      EXPECT_LT(s.arm.vz, 0.0);  // up
    }
  }
  EXPECT_GT(lift_steps, 3);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.gripper, teleop::Gripper::kClosed);
  EXPECT_EQ(pick.gripper(), teleop::Gripper::kClosed);
}

// Dead reckoning counts what was sent, not what was commanded: with the
// commands zeroed (nothing sent) the estimates stay put, and they move by
// exactly the travel sent.
TEST(PickSubtasks, DeadReckoningCountsOnlyTheTravelSent) {
  {
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kGraspLift);
    const Synthetic f = frame({});
    AutonomousStep s;
    double t = 0.0;
    for (; s.phase != PickPhase::kLift && t < 1.0; t += kDt) s = pick.step(f.vision, f.depth, t, {});
    ASSERT_EQ(s.phase, PickPhase::kLift);
    for (int i = 0; i < 30; ++i, t += kDt) {  // 1 s of lift commands, all zeroed
      s = pick.step(f.vision, f.depth, t, {});
      ASSERT_EQ(s.phase, PickPhase::kLift) << i;
      EXPECT_LT(s.arm.vz, 0.0);             // still asking to go up
      EXPECT_DOUBLE_EQ(s.error.ez, -0.05);  // lift_m, none of it done
    }
    teleop::Twist up_1cm;
    up_1cm.vz = -0.01;
    for (int i = 0; i < 4; ++i, t += kDt) EXPECT_EQ(pick.step(f.vision, f.depth, t, up_1cm).phase, PickPhase::kLift);
    EXPECT_EQ(pick.step(f.vision, f.depth, t, up_1cm).phase, PickPhase::kDone);  // 5 cm sent
  }
  {
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kSelect);
    const Synthetic seen = frame({{{400, 240}}});  // 80 px right, top 0.47 m away
    ASSERT_EQ(pick.step(seen.vision, seen.depth, 0.0, {}).phase, PickPhase::kDone);
    pick.begin(PickGoal::kCentre);
    const double ex = 80.0 * 0.47 / 615.0;
    AutonomousStep s = pick.step(seen.vision, seen.depth, kDt, {});
    EXPECT_NEAR(s.error.ex, ex, 1e-9);
    const Synthetic unseen = frame({});  // the target missed for a few frames
    for (int i = 2; i < 5; ++i) {
      s = pick.step(unseen.vision, unseen.depth, i * kDt, {});
      ASSERT_EQ(s.phase, PickPhase::kCentre);
      EXPECT_GT(s.arm.vx, 0.0);
      EXPECT_NEAR(s.error.ex, ex, 1e-9);  // commanded, but nothing sent: not moved
    }
    teleop::Twist right_2cm;
    right_2cm.vx = 0.02;
    s = pick.step(unseen.vision, unseen.depth, 5 * kDt, right_2cm);
    EXPECT_NEAR(s.error.ex, ex - 0.02, 1e-9);
    EXPECT_NEAR(s.error.ey, 0.0, 1e-9);
  }
}

TEST(PickSubtasks, SetTargetSnapsToTheNearestCentroidOrKeepsThePoint) {
  behaviors::PickBehavior pick(unit_config());
  const Synthetic f = frame({{{320, 240}}, {{480, 300}, 45.0}});
  pick.observe(f.vision, f.depth);
  EXPECT_EQ(pick.set_target({470, 310}), cv::Point2d(480, 300));
  EXPECT_EQ(pick.set_target({100, 400}), cv::Point2d(100, 400));  // on no object
  pick.set_target({475, 295});
  // A later goal goes for the operator's object, not the nearest one.
  pick.begin(PickGoal::kCentre);
  const AutonomousStep s = pick.step(f.vision, f.depth, kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kCentre);
  EXPECT_GT(s.error.ex, 0.02);
  EXPECT_GT(s.error.ey, 0.0);
}

TEST(PickSubtasks, ObserveFollowsTheTargetWhileTheOperatorDrives) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic f0 = frame({{{330, 240}}, {{480, 240}}});
  pick.step(f0.vision, f0.depth, 0.0, {});
  // The operator moves the arm: the view shifts by 150 px in 15 frames (more
  // than the association gate in total, 10 px a frame).
  for (int i = 1; i <= 15; ++i) {
    const Synthetic f = frame({{{330.0 - 10.0 * i, 240}}, {{480.0 - 10.0 * i, 240}}});
    pick.observe(f.vision, f.depth);
  }
  ASSERT_TRUE(pick.target_px());
  EXPECT_EQ(*pick.target_px(), cv::Point2d(180, 240));
  // A jump of 120 px with frames missed: the goal's first frame reacquires it
  // with the wider gate.
  pick.begin(PickGoal::kCentre);
  const Synthetic jumped = frame({{{300, 240}}, {{450, 240}}});
  const AutonomousStep s = pick.step(jumped.vision, jumped.depth, 16 * kDt, {});
  EXPECT_EQ(s.phase, PickPhase::kCentre);
  EXPECT_EQ(*pick.target_px(), cv::Point2d(300, 240));
}

// The runner: goal by goal on one target, the loop handed back in between.
class IdleJoystick : public teleop::JoystickInput {
 public:
  teleop::JoystickState state() const override { return {}; }
  std::vector<teleop::ButtonEvent> take_events() override { return {}; }
};
class NullSink : public teleop::CommandSink {
 public:
  void send(const teleop::MotionCommand&) override {}
};

TEST(PickSubtasks, RunnerRunsGoalsOneAtATimeAndHandsTheLoopBack) {
  IdleJoystick joystick;
  NullSink sink;
  teleop::ControlLoop loop(teleop::ControlLoopConfig{}, joystick, sink);
  behaviors::PickRunner runner(unit_config(), loop, std::nullopt);
  EXPECT_FALSE(runner.status().running);
  EXPECT_FALSE(runner.status().goal);
  const auto now = teleop::Clock::now();
  const Synthetic off = frame({{{400, 240}, 30.0}});
  runner.on_frame(off.vision, off.depth, 0.0, now);  // idle: observed only
  EXPECT_FALSE(loop.status().autonomous);

  runner.start(PickGoal::kSelect);
  runner.on_frame(off.vision, off.depth, kDt, now);
  behaviors::PickRunnerStatus st = runner.status();
  EXPECT_EQ(st.goal, PickGoal::kSelect);
  EXPECT_EQ(st.phase, PickPhase::kDone);
  EXPECT_FALSE(st.running);
  EXPECT_TRUE(st.finished());
  ASSERT_TRUE(st.target_px);
  EXPECT_EQ(*st.target_px, cv::Point2d(400, 240));

  runner.start(PickGoal::kCentre);
  runner.on_frame(off.vision, off.depth, 2 * kDt, now);
  loop.step(now);
  st = runner.status();
  EXPECT_EQ(st.phase, PickPhase::kCentre);
  EXPECT_TRUE(st.running);
  EXPECT_FALSE(st.finished());
  EXPECT_TRUE(loop.status().autonomous);
  const Synthetic there = frame({{{320, 240}, 30.0}});
  runner.on_frame(there.vision, there.depth, 3 * kDt, now);
  loop.step(now);
  st = runner.status();
  EXPECT_EQ(st.phase, PickPhase::kDone);
  EXPECT_FALSE(loop.status().autonomous);  // handed back

  runner.start(PickGoal::kAlign);
  runner.on_frame(there.vision, there.depth, 4 * kDt, now);
  loop.step(now);
  EXPECT_TRUE(loop.status().autonomous);
  runner.cancel();
  loop.step(now);
  st = runner.status();
  EXPECT_EQ(st.phase, PickPhase::kFailed);
  EXPECT_EQ(st.failure, "cancelled");
  EXPECT_FALSE(loop.status().autonomous);
}

// A runner on a real control loop, both stepped on a simulated clock: frame k
// (at k/30 s) is one runner frame, then one loop tick.
struct RunnerRig {
  explicit RunnerRig(const behaviors::PickBehaviorConfig& config)
      : loop(teleop::ControlLoopConfig{}, joystick, sink), runner(config, loop, std::nullopt) {
    loop.set_link_up(true);
  }
  void frame(const Synthetic& f) {
    const teleop::Clock::time_point now =
        start + std::chrono::duration_cast<teleop::Clock::duration>(std::chrono::duration<double>(k * kDt));
    runner.on_frame(f.vision, f.depth, k * kDt, now);
    joystick.set_now(now);
    loop.step(now);
    ++k;
  }
  teleop::Twist sent() const { return loop.status().last.arm; }  // by the last tick

  RestingJoystick joystick;
  NullSink sink;
  teleop::ControlLoop loop;
  behaviors::PickRunner runner;
  const teleop::Clock::time_point start = teleop::Clock::now();
  int k = 0;
};

// The runner feeds the behaviour the loop's sent travel: a lift under an
// e-stop is not done however long it is commanded; once the reset and resume
// let the motion out, it lifts and is done.
TEST(PickSubtasks, RunnerDeadReckonsWhatTheLoopSent) {
  behaviors::PickBehaviorConfig config = unit_config();
  config.phase_timeout_s = 8.0;
  RunnerRig rig(config);
  const Synthetic f = frame({});
  rig.loop.engage_estop();
  rig.runner.start(PickGoal::kGraspLift);
  for (int i = 0; i < 60; ++i) rig.frame(f);  // 2 s: the 0.3 s close, then lifting into a stopped arm
  EXPECT_EQ(rig.runner.status().phase, PickPhase::kLift);
  EXPECT_TRUE(rig.sent().is_zero());
  ASSERT_TRUE(rig.loop.reset_estop());
  ASSERT_TRUE(rig.loop.resume());
  int frames = 0;
  for (; frames < 60 && !rig.runner.status().finished(); ++frames) rig.frame(f);
  EXPECT_EQ(rig.runner.status().phase, PickPhase::kDone) << rig.runner.status().failure;
  EXPECT_GT(frames, 5);  // 5 cm at the controller's speed, once it was sent
}

// Paused: zero twists (the loop stays autonomous, so the stick does not drive
// either), no steps, no timeout however long; resumed, the goal goes on with
// its clock where it stood.
TEST(PickSubtasks, RunnerPauseStopsTheGoalAndItsClock) {
  RunnerRig rig(unit_config());                       // phase timeout 2 s
  const Synthetic off = frame({{{400, 240}, 30.0}});  // never centred: these frames do not follow the arm
  rig.runner.set_target({400, 240});
  rig.runner.start(PickGoal::kCentre);
  for (int i = 0; i < 10; ++i) rig.frame(off);  // 0.33 s of the goal's 2 s
  EXPECT_GT(rig.sent().vx, 0.0);
  rig.runner.pause();
  EXPECT_TRUE(rig.runner.paused());
  const std::uint64_t steps = rig.runner.status().steps;
  for (int i = 0; i < 90; ++i) {  // 3 s
    rig.frame(off);
    ASSERT_TRUE(rig.sent().is_zero()) << i;
    ASSERT_TRUE(rig.loop.status().autonomous) << i;
  }
  behaviors::PickRunnerStatus st = rig.runner.status();
  EXPECT_EQ(st.phase, PickPhase::kCentre);
  EXPECT_EQ(st.failure, "");
  EXPECT_TRUE(st.paused);
  EXPECT_EQ(st.steps, steps);
  rig.runner.resume();
  EXPECT_FALSE(rig.runner.paused());
  rig.frame(off);
  EXPECT_EQ(rig.runner.status().phase, PickPhase::kCentre);
  EXPECT_GT(rig.sent().vx, 0.0);
  while (rig.k < 400 && !rig.runner.status().finished()) rig.frame(off);
  st = rig.runner.status();
  EXPECT_EQ(st.failure, "timeout in centre");
  // Steps at 0, 1/30, ... s of the goal's own clock (the first after the
  // resume at the time of the last before the pause): the timeout (> 2 s)
  // comes 61 or 62 steps in, plus that repeated instant.
  EXPECT_GE(st.steps, 62u);
  EXPECT_LE(st.steps, 63u);

  // A paused goal cancelled (marked failed, or the trial aborted): handed back.
  rig.runner.start(PickGoal::kCentre);
  rig.frame(off);
  rig.runner.pause();
  rig.runner.cancel();
  rig.frame(off);
  st = rig.runner.status();
  EXPECT_FALSE(st.paused);
  EXPECT_EQ(st.failure, "cancelled");
  EXPECT_FALSE(rig.loop.status().autonomous);
}

// The HUD's finger marks: half the opening (5 cm) either side of the centroid
// along the grasp line, at the object's top: 4 cm high on a table 0.5 m
// away, 0.46 m from the camera, 615 px focal length: 615 * 0.05 / 0.46 =
// 66.85 px. On screen the angle turns counter-clockwise (towards image -y).
TEST(PickSubtasks, TheFingerMarksAreHalfTheOpeningEitherSideAtTheObjectsTop) {
  vision::VisionResult r;
  vision::DetectedObject o;
  o.centroid_px = {300, 200};
  o.grasp_angle_deg = 90.0;
  const vision::CameraIntrinsics camera{};
  EXPECT_FALSE(behaviors::finger_marks_px(o, r, camera, 0.05));  // no height, no table
  o.height_m = 0.04;
  EXPECT_FALSE(behaviors::finger_marks_px(o, r, camera, 0.05));  // no table
  r.distances.plane_m = 0.5;
  const auto marks = behaviors::finger_marks_px(o, r, camera, 0.05);
  ASSERT_TRUE(marks);
  EXPECT_NEAR((*marks)[0].x, 300.0, 1e-9);
  EXPECT_NEAR((*marks)[0].y, 200.0 + 66.848, 1e-3);
  EXPECT_NEAR((*marks)[1].y, 200.0 - 66.848, 1e-3);
  o.grasp_angle_deg = 0.0;
  o.height_m = 0.2;  // nearer: wider apart on screen (615 * 0.05 / 0.3 = 102.5)
  const auto near = behaviors::finger_marks_px(o, r, camera, 0.05);
  ASSERT_TRUE(near);
  EXPECT_NEAR((*near)[1].x - 300.0, 102.5, 1e-9);
  EXPECT_NEAR((*near)[1].y, 200.0, 1e-9);
}

// The HUD's target box (station and study rig alike): the tracked object, or
// after the robot's own selection (nothing tracked) the detection under the
// pick's target, if one is within 40 px.
TEST(PickSubtasks, TheShownTargetIsTheTrackedObjectOrTheOneUnderThePicksTarget) {
  vision::VisionResult r;
  for (const cv::Point2d c : {cv::Point2d(100, 100), cv::Point2d(300, 200), cv::Point2d(330, 210)}) {
    vision::DetectedObject o;
    o.id = static_cast<int>(r.objects.size()) + 1;
    o.centroid_px = c;
    r.objects.push_back(o);
  }
  behaviors::PickRunnerStatus pick;
  EXPECT_EQ(behaviors::shown_target(r, pick), nullptr);  // the pick has no target yet
  EXPECT_EQ(behaviors::shown_target(r, std::nullopt), nullptr);
  pick.target_px = cv::Point2d(322, 206);  // 22 px from object 2, 9 px from object 3
  ASSERT_NE(behaviors::shown_target(r, pick), nullptr);
  EXPECT_EQ(behaviors::shown_target(r, pick)->id, 3);
  pick.target_px = cv::Point2d(200, 150);  // more than 40 px from every object
  EXPECT_EQ(behaviors::shown_target(r, pick), nullptr);
  r.target = vision::TrackedTarget{};  // the pipeline tracks object 1: that one, wherever the pick's target is
  r.target->object_id = 1;
  pick.target_px = cv::Point2d(330, 210);
  ASSERT_NE(behaviors::shown_target(r, pick), nullptr);
  EXPECT_EQ(behaviors::shown_target(r, pick)->id, 1);
  r.target->track.lost = true;  // the tracker lost it: the pick's own target again
  ASSERT_NE(behaviors::shown_target(r, pick), nullptr);
  EXPECT_EQ(behaviors::shown_target(r, pick)->id, 3);
  r.target->track.lost = false;
  r.target->object_id = 0;  // a point selection the tracker follows: no box, not the pick's
  EXPECT_EQ(behaviors::shown_target(r, pick), nullptr);
}

}  // namespace
}  // namespace vap
