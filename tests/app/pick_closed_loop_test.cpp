// Closed loop without ROS (issue 5): the simulated world, the vision pipeline on
// its rendered (noisy) camera frames, the pick behaviour and the arm controller
// at 30 Hz with one frame of delay (the command of tick k uses the frame
// rendered at tick k - 1). A scene counts when the world reports the object
// held after the lift. Scenes run on two worker threads.
//
// PickClosedLoop: the whole pick (PickGoal::kFullPick). PickSubtasks (issue 6,
// deliverable 5): the five bin-picking subtasks one goal at a time, in both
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

// One simulated scene in closed loop: world, pipeline, behaviour, and the tick
// counter that goals and manual modules share.
class SimPick {
 public:
  SimPick(std::uint64_t seed, bool cluttered, const vision::TabletopRenderer& renderer)
      : config_(make_config(seed, cluttered)), world_(config_), renderer_(renderer), pick_(pick_config()) {}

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
        s = pick_.step(*previous_, previous_depth_, now);
        world_.set_arm_command(s.arm);
        set_gripper(s.gripper == teleop::Gripper::kClosed);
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
      if (previous_) pick_.observe(*previous_, previous_depth_, k_ / kRateHz);
      world_.set_arm_command(arm);
      advance();
    }
    world_.set_arm_command({});
  }
  // Renders and processes one frame so that the behaviour has one to look at.
  void look() {
    advance();
    ++k_;
    pick_.observe(*previous_, previous_depth_, k_ / kRateHz);
  }

  // The world object (1-based id) whose top centre projects nearest to image_px.
  int object_at(cv::Point2d image_px) const {
    const vision::CameraPose cam = world_.camera_pose();
    const vision::CameraIntrinsics& in = renderer_.options().intrinsics;
    int best_id = -1;
    double best = std::numeric_limits<double>::infinity();
    const auto& objects = world_.scene().objects;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const vision::TabletopObject& o = objects[i];
      if (o.distractor) continue;
      const double dx = o.x_m - cam.x_m, dy = o.y_m - cam.y_m, z = cam.z_m - o.height_m;
      const double xc = dx * std::cos(cam.roll_rad) + dy * std::sin(cam.roll_rad);
      const double yc = dx * std::sin(cam.roll_rad) - dy * std::cos(cam.roll_rad);
      const cv::Point2d p(in.cx + in.fx * xc / z, in.cy + in.fy * yc / z);
      const double d = cv::norm(p - image_px);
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
  behaviors::PickBehavior& pick() { return pick_; }
  const vision::VisionResult* last_vision() const { return previous_ ? &*previous_ : nullptr; }
  double time_s() const { return time_s_; }
  int frames() const { return frames_; }
  double render_ms() const { return render_ms_; }
  double vision_ms() const { return vision_ms_; }
  const std::string& grasp_reason() const { return grasp_reason_; }
  bool held() const { return world_.held_object() > 0; }

 private:
  static sim::SimConfig make_config(std::uint64_t seed, bool cluttered) {
    sim::SimConfig c;
    c.seed = seed;
    c.cluttered = cluttered;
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
  std::string grasp_reason_;
  double time_s_ = 0.0;
  int frames_ = 0;
  double render_ms_ = 0.0, vision_ms_ = 0.0;  // totals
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

// The whole pick, as issue 5's closed loop.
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
// prints one line per scene in seed order and returns how many were held.
int run_scenes(const char* name, bool cluttered, int count, const Scenario& scenario, int first = 1) {
  const vision::TabletopRenderer renderer;  // default noise, as the simulated robot's camera
  std::vector<SceneOutcome> outcomes(static_cast<std::size_t>(count));
  std::atomic<int> next{0};
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < count; i = next++)
      outcomes[static_cast<std::size_t>(i)] =
          run_scene(static_cast<std::uint64_t>(first + i), cluttered, renderer, scenario);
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
        "[%s %s] seed %2llu: %-4s phase %-7s t=%5.2f s collisions %llu (render %.1f, vision %.1f ms/frame) %s\n",
        name, mode, static_cast<unsigned long long>(o.seed), o.held ? "HELD" : "miss", behaviors::to_string(o.phase),
        o.time_s, static_cast<unsigned long long>(o.collisions), o.render_ms / std::max(1, o.frames),
        o.vision_ms / std::max(1, o.frames), o.reason.c_str());
  }
  std::printf("[%s %s] held %d of %d (%.1f s wall)\n", name, mode, held, count, wall);
  std::fflush(stdout);
  return held;
}

TEST(PickClosedLoop, DISABLED_Debug) {
  const char* seed = std::getenv("VAP_PICK_SEED");
  run_scenes("pick", std::getenv("VAP_PICK_CLUTTERED") != nullptr, 1, full_pick, seed ? std::atoi(seed) : 1);
}

TEST(PickClosedLoop, GraspsAndLiftsOnAtLeast18Of20UnclutteredScenes) {
  const int held = run_scenes("pick", false, 20, full_pick);
  EXPECT_GE(held, 18);
}

// Measured and printed, not asserted (cluttered scenes hold covered objects,
// distractors and neighbours in the fingers' way).
TEST(PickClosedLoop, ClutteredScenesAreMeasured) {
  const int held = run_scenes("pick", true, 20, full_pick);
  RecordProperty("cluttered_held_of_20", held);
  SUCCEED();
}

// ---------------------------------------------------------------------------
// Subtasks one at a time in closed loop.

// (a) The graph's "rotate, then lower" branch, all autonomous.
TEST(PickSubtasks, SelectCentreAlignDescendGraspOnAtLeast9Of10) {
  const int held = run_scenes("goals s-c-a-d-g", false, 10, [](SimPick& scene, std::string& reason) {
    return run_goals(scene, {PickGoal::kSelect, PickGoal::kCentre, PickGoal::kAlign, PickGoal::kDescend,
                             PickGoal::kGraspLift},
                     reason);
  });
  EXPECT_GE(held, 9);
}

// (b) "Lower, then rotate".
TEST(PickSubtasks, SelectCentreDescendAlignGraspOnAtLeast9Of10) {
  const int held = run_scenes("goals s-c-d-a-g", false, 10, [](SimPick& scene, std::string& reason) {
    return run_goals(scene, {PickGoal::kSelect, PickGoal::kCentre, PickGoal::kDescend, PickGoal::kAlign,
                             PickGoal::kGraspLift},
                     reason);
  });
  EXPECT_GE(held, 9);
}

// (c) A manual module between selection and XY: the operator moves the arm by
// 4 cm (odd seeds: driven with the stick over 0.5 s, the behaviour observing
// the frames; even seeds: 3 cm at once, as after frames the behaviour missed).
// The centre goal must go on with the selected object: the held one.
TEST(PickSubtasks, ManualMoveBetweenSelectionAndCentringKeepsTheSelectedObject) {
  const int held = run_scenes("manual move", false, 6, [](SimPick& scene, std::string& reason) {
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
  });
  EXPECT_GE(held, 5);
}

// (d) The operator clicks an object that is not the nearest to the image
// centre (the autonomous selector's choice): that one is picked.
TEST(PickSubtasks, OperatorSelectionIsTheObjectPicked) {
  const int held = run_scenes("set_target", false, 6, [](SimPick& scene, std::string& reason) {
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
  });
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
  return c;
}

struct SynthObject {
  cv::Point2d px;
  double angle_deg = 0.0;
};

Synthetic frame(std::vector<SynthObject> objects, double plane_m = 0.5, double top_m = 0.47) {
  Synthetic s;
  s.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(plane_m * 1000.0));
  s.vision.distances.plane_m = plane_m;
  int id = 0;
  for (const SynthObject& o : objects) {
    vision::DetectedObject d;
    d.id = ++id;
    d.centroid_px = o.px;
    d.grasp_angle_deg = o.angle_deg;
    d.bbox = cv::Rect(static_cast<int>(o.px.x) - 20, static_cast<int>(o.px.y) - 20, 40, 40);
    s.depth(d.bbox & cv::Rect(0, 0, 640, 480)).setTo(cv::Scalar(top_m * 1000.0));
    s.vision.objects.push_back(d);
  }
  return s;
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
  const AutonomousStep s = pick.step(f.vision, f.depth, 0.0);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  ASSERT_TRUE(s.start_tracking_at);
  EXPECT_EQ(*s.start_tracking_at, cv::Point(350, 250));
  ASSERT_TRUE(pick.target_px());
  EXPECT_EQ(*pick.target_px(), cv::Point2d(350, 250));
  EXPECT_EQ(s.arm.vx, 0.0);
  // Finished: no motion until the next begin().
  EXPECT_EQ(pick.step(f.vision, f.depth, kDt).phase, PickPhase::kDone);
}

TEST(PickSubtasks, SelectWithoutObjectsTimesOut) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic f = frame({});
  AutonomousStep s;
  for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(f.vision, f.depth, i * kDt);
  EXPECT_EQ(s.phase, PickPhase::kFailed);
  EXPECT_EQ(s.failure, "timeout in select");
}

TEST(PickSubtasks, CentreMovesTowardsTheTargetAndIsDoneWhenCentred) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic off = frame({{{400, 240}, 30.0}});
  ASSERT_EQ(pick.step(off.vision, off.depth, 0.0).phase, PickPhase::kDone);
  pick.begin(PickGoal::kCentre);
  AutonomousStep s = pick.step(off.vision, off.depth, kDt);
  EXPECT_EQ(s.phase, PickPhase::kCentre);
  EXPECT_GT(s.arm.vx, 0.0);  // the target is right of the centre
  EXPECT_EQ(s.arm.wz, 0.0);  // no rotation in the XY goal
  EXPECT_EQ(s.gripper, teleop::Gripper::kOpen);
  const Synthetic there = frame({{{321, 240}, 30.0}});  // 0.8 mm off
  s = pick.step(there.vision, there.depth, 2 * kDt);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.arm.vx, 0.0);
}

TEST(PickSubtasks, CentreFailsOnTimeoutAndOnTargetLost) {
  {
    behaviors::PickBehavior pick(unit_config());
    const Synthetic off = frame({{{400, 240}}});
    pick.begin(PickGoal::kCentre);  // no selection: it selects itself and says so
    AutonomousStep s = pick.step(off.vision, off.depth, 0.0);
    EXPECT_EQ(s.phase, PickPhase::kCentre);
    EXPECT_NE(s.note.find("no target"), std::string::npos) << s.note;
    for (int i = 1; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(off.vision, off.depth, i * kDt);
    EXPECT_EQ(s.phase, PickPhase::kFailed);  // the synthetic target never moves
    EXPECT_EQ(s.failure, "timeout in centre");
  }
  {
    behaviors::PickBehavior pick(unit_config());
    const Synthetic off = frame({{{400, 240}}});
    pick.begin(PickGoal::kSelect);
    pick.step(off.vision, off.depth, 0.0);
    pick.begin(PickGoal::kCentre);
    const Synthetic gone = frame({{{100, 100}}});  // only an object beyond the gates
    AutonomousStep s;
    int steps = 0;
    for (; steps < 30 && s.phase != PickPhase::kFailed; ++steps) s = pick.step(gone.vision, gone.depth, (steps + 1) * kDt);
    EXPECT_EQ(s.phase, PickPhase::kFailed);
    EXPECT_EQ(s.failure, "target lost while centre");
    EXPECT_EQ(steps, unit_config().max_lost_frames + 1);
  }
  {
    behaviors::PickBehavior pick(unit_config());
    pick.begin(PickGoal::kDescend);  // nothing to select
    const Synthetic none = frame({});
    AutonomousStep s;
    for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(none.vision, none.depth, i * kDt);
    EXPECT_EQ(s.phase, PickPhase::kFailed);
    EXPECT_EQ(s.failure, "no target: run object selection first (no object to select)");
  }
}

TEST(PickSubtasks, AlignRotatesAndIsDoneWhenAligned) {
  behaviors::PickBehavior pick(unit_config());
  pick.set_target({320, 240});  // nothing seen yet: the point itself
  pick.begin(PickGoal::kAlign);
  const Synthetic turned = frame({{{322, 241}, 30.0}});
  AutonomousStep s = pick.step(turned.vision, turned.depth, 0.0);
  EXPECT_EQ(s.phase, PickPhase::kAlign);
  EXPECT_LT(s.arm.wz, 0.0);  // eroll = -30°
  const Synthetic aligned = frame({{{322, 241}, 179.0}});  // 1° off 180°
  s = pick.step(aligned.vision, aligned.depth, kDt);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  // Timeout: the angle never changes.
  pick.begin(PickGoal::kAlign);
  for (int i = 0; i < 90 && s.phase != PickPhase::kFailed; ++i) s = pick.step(turned.vision, turned.depth, (i + 2) * kDt);
  EXPECT_EQ(s.failure, "timeout in align");
}

TEST(PickSubtasks, DescendMeasuresTheHeightHighUpAndIsDoneAtTheGraspHeight) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic high = frame({{{320, 240}, 0.0}}, 0.5, 0.47);  // 3 cm thick, centred, aligned
  ASSERT_EQ(pick.step(high.vision, high.depth, 0.0).phase, PickPhase::kDone);
  pick.begin(PickGoal::kDescend);
  AutonomousStep s;
  int i = 1;
  for (; i < 10 && s.phase != PickPhase::kDescend; ++i) s = pick.step(high.vision, high.depth, i * kDt);
  ASSERT_EQ(s.phase, PickPhase::kDescend);
  ASSERT_TRUE(pick.object_height_m());
  EXPECT_NEAR(*pick.object_height_m(), 0.03, 0.002);
  const Synthetic mid = frame({{{320, 240}, 0.0}}, 0.235, 0.205);  // 2 cm above the grasp height
  s = pick.step(mid.vision, mid.depth, i++ * kDt);
  EXPECT_EQ(s.phase, PickPhase::kDescend);
  EXPECT_NEAR(s.error.ez, 0.02, 0.002);
  EXPECT_GT(s.arm.vz, 0.0);  // down
  // At the grasp height the camera is 0.20 - 0.015 m above the top.
  const Synthetic low = frame({{{320, 240}, 0.0}}, 0.215, 0.185);
  s = pick.step(low.vision, low.depth, i * kDt);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.gripper, teleop::Gripper::kOpen);
}

TEST(PickSubtasks, GraspLiftClosesWaitsLiftsAndKeepsTheGripperClosed) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kGraspLift);  // needs no target
  const Synthetic f = frame({});
  AutonomousStep s = pick.step(f.vision, f.depth, 0.0);
  EXPECT_EQ(s.phase, PickPhase::kClose);
  EXPECT_EQ(s.gripper, teleop::Gripper::kClosed);
  EXPECT_EQ(s.arm.vz, 0.0);
  double t = 0.0;
  while (s.phase == PickPhase::kClose && t < 1.0) s = pick.step(f.vision, f.depth, t += kDt);
  EXPECT_EQ(s.phase, PickPhase::kLift);
  EXPECT_NEAR(t, unit_config().close_wait_s, 1.5 * kDt);
  int lift_steps = 0;
  for (; s.phase == PickPhase::kLift && lift_steps < 300; ++lift_steps) {
    s = pick.step(f.vision, f.depth, t += kDt);
    if (s.phase == PickPhase::kLift) {
      EXPECT_LT(s.arm.vz, 0.0);  // up
    }
  }
  EXPECT_GT(lift_steps, 3);
  EXPECT_EQ(s.phase, PickPhase::kDone);
  EXPECT_EQ(s.gripper, teleop::Gripper::kClosed);
  EXPECT_EQ(pick.gripper(), teleop::Gripper::kClosed);
}

TEST(PickSubtasks, SetTargetSnapsToTheNearestCentroidOrKeepsThePoint) {
  behaviors::PickBehavior pick(unit_config());
  const Synthetic f = frame({{{320, 240}}, {{480, 300}, 45.0}});
  pick.observe(f.vision, f.depth, 0.0);
  EXPECT_EQ(pick.set_target({470, 310}), cv::Point2d(480, 300));
  EXPECT_EQ(pick.set_target({100, 400}), cv::Point2d(100, 400));  // on no object
  pick.set_target({475, 295});
  // A later goal goes for the operator's object, not the nearest one.
  pick.begin(PickGoal::kCentre);
  const AutonomousStep s = pick.step(f.vision, f.depth, kDt);
  EXPECT_EQ(s.phase, PickPhase::kCentre);
  EXPECT_GT(s.error.ex, 0.02);
  EXPECT_GT(s.error.ey, 0.0);
}

TEST(PickSubtasks, ObserveFollowsTheTargetWhileTheOperatorDrives) {
  behaviors::PickBehavior pick(unit_config());
  pick.begin(PickGoal::kSelect);
  const Synthetic f0 = frame({{{330, 240}}, {{480, 240}}});
  pick.step(f0.vision, f0.depth, 0.0);
  // The operator moves the arm: the view shifts by 150 px in 15 frames (more
  // than the association gate in total, 10 px a frame).
  for (int i = 1; i <= 15; ++i) {
    const Synthetic f = frame({{{330.0 - 10.0 * i, 240}}, {{480.0 - 10.0 * i, 240}}});
    pick.observe(f.vision, f.depth, i * kDt);
  }
  ASSERT_TRUE(pick.target_px());
  EXPECT_EQ(*pick.target_px(), cv::Point2d(180, 240));
  // A jump of 120 px with frames missed: the goal's first frame reacquires it
  // with the wider gate.
  pick.begin(PickGoal::kCentre);
  const Synthetic jumped = frame({{{300, 240}}, {{450, 240}}});
  const AutonomousStep s = pick.step(jumped.vision, jumped.depth, 16 * kDt);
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

}  // namespace
}  // namespace vap
