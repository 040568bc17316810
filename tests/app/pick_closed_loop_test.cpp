// Closed loop without ROS (issue 5): the simulated world, the vision pipeline on
// its rendered (noisy) camera frames, the pick behaviour and the arm controller
// at 30 Hz with one frame of delay (the command of tick k uses the frame
// rendered at tick k - 1). A scene counts when the world reports the object
// held after the lift. Scenes run on two worker threads.
//
// To look at one scene: app_tests --gtest_also_run_disabled_tests
//   --gtest_filter=PickClosedLoop.DISABLED_Debug with VAP_PICK_SEED=<n>,
//   VAP_PICK_CLUTTERED=1 for a cluttered one, VAP_PICK_TRACE=1 to print every step.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "behaviors/pick_behavior.hpp"
#include "sim/sim_world.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap {
namespace {

constexpr double kRateHz = 30.0;
constexpr int kPhysicsSubsteps = 3;      // 90 Hz physics under the 30 Hz loop
constexpr double kMaxSceneTimeS = 35.0;  // beyond the behaviour's own total timeout
constexpr int kWorkers = 2;

struct SceneOutcome {
  std::uint64_t seed = 0;
  bool held = false;
  behaviors::PickPhase phase = behaviors::PickPhase::kSelect;
  double time_s = 0.0;
  std::string reason;  // behaviour failure, grasp failure, or why not held
  std::uint64_t collisions = 0;
  int frames = 0;
  double render_ms = 0.0, vision_ms = 0.0;  // totals
};

SceneOutcome run_scene(std::uint64_t seed, bool cluttered, const vision::TabletopRenderer& renderer) {
  sim::SimConfig config;
  config.seed = seed;
  config.cluttered = cluttered;
  sim::SimWorld world(config);
  vision::VisionPipeline pipeline;
  behaviors::PickBehaviorConfig pick_config;
  pick_config.intrinsics = renderer.options().intrinsics;
  pick_config.camera_offset_m = config.camera_offset_m;
  behaviors::PickBehavior pick(pick_config);

  SceneOutcome out;
  out.seed = seed;
  const double dt = 1.0 / kRateHz;
  std::optional<vision::VisionResult> previous;  // the frame of the last tick
  cv::Mat previous_depth;
  bool closed = false;
  std::string grasp_reason;
  for (int k = 0; k * dt < kMaxSceneTimeS; ++k) {
    const double now = k * dt;
    if (previous) {
      const behaviors::AutonomousStep s = pick.step(*previous, previous_depth, now);
      world.set_arm_command(s.arm);
      const bool want_closed = s.gripper == teleop::Gripper::kClosed;
      if (want_closed != closed) {
        const sim::GraspResult g = world.set_gripper(want_closed);
        if (want_closed && !g.success) grasp_reason = "grasp failed: " + g.reason;
        closed = want_closed;
      }
      out.phase = s.phase;
      if (std::getenv("VAP_PICK_TRACE") != nullptr) {
        std::printf("  t=%.2f %-7s objs=%zu e=(%.4f %.4f %.4f %.1fdeg) dr=%d", now, behaviors::to_string(s.phase),
                    previous->objects.size(), s.error.ex, s.error.ey, s.error.ez, s.error.eroll * 57.29578,
                    s.dead_reckoning ? 1 : 0);
        for (const auto& o : previous->objects)
          std::printf(" (%.0f,%.0f a%.0f)", o.centroid_px.x, o.centroid_px.y, o.grasp_angle_deg);
        std::printf("\n");
      }
      if (s.phase == behaviors::PickPhase::kDone || s.phase == behaviors::PickPhase::kFailed) {
        out.time_s = now;
        out.reason = s.failure;
        break;
      }
    }
    const sim::CameraView view = world.camera_view();
    const auto t0 = std::chrono::steady_clock::now();
    const vision::TabletopFrame frame = renderer.render(view.scene, view.camera, static_cast<std::uint64_t>(k) + 1);
    const auto t1 = std::chrono::steady_clock::now();
    previous = pipeline.process(frame.color, frame.depth);
    out.render_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    out.vision_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    ++out.frames;
    previous_depth = frame.depth;
    for (int i = 0; i < kPhysicsSubsteps; ++i) world.step(dt / kPhysicsSubsteps);
    out.time_s = now;
  }
  out.held = world.held_object() > 0 && out.phase == behaviors::PickPhase::kDone;
  out.collisions = world.fault_counts().collisions;
  if (!out.held) {
    if (!grasp_reason.empty()) out.reason += (out.reason.empty() ? "" : "; ") + grasp_reason;
    if (out.reason.empty()) out.reason = "not held";
  }
  return out;
}

// Runs seeds first .. first + count - 1 on two worker threads (each scene has
// its own world, pipeline and behaviour; the renderer is const and shared),
// prints one line per scene in seed order and returns how many were held.
int run_scenes(bool cluttered, int count, int first = 1) {
  const vision::TabletopRenderer renderer;  // default noise, as the simulated robot's camera
  std::vector<SceneOutcome> outcomes(static_cast<std::size_t>(count));
  std::atomic<int> next{0};
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (int i = next++; i < count; i = next++)
      outcomes[static_cast<std::size_t>(i)] = run_scene(static_cast<std::uint64_t>(first + i), cluttered, renderer);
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
        "[pick %s] seed %2llu: %-4s phase %-7s t=%5.2f s collisions %llu (render %.1f, vision %.1f ms/frame) %s\n",
        mode, static_cast<unsigned long long>(o.seed), o.held ? "HELD" : "miss", behaviors::to_string(o.phase),
        o.time_s, static_cast<unsigned long long>(o.collisions), o.render_ms / std::max(1, o.frames),
        o.vision_ms / std::max(1, o.frames), o.reason.c_str());
  }
  std::printf("[pick %s] held %d of %d (%.1f s wall)\n", mode, held, count, wall);
  std::fflush(stdout);
  return held;
}

TEST(PickClosedLoop, DISABLED_Debug) {
  const char* seed = std::getenv("VAP_PICK_SEED");
  run_scenes(std::getenv("VAP_PICK_CLUTTERED") != nullptr, 1, seed ? std::atoi(seed) : 1);
}

TEST(PickClosedLoop, GraspsAndLiftsOnAtLeast18Of20UnclutteredScenes) {
  const int held = run_scenes(false, 20);
  EXPECT_GE(held, 18);
}

// Measured and printed, not asserted (cluttered scenes hold covered objects,
// distractors and neighbours in the fingers' way).
TEST(PickClosedLoop, ClutteredScenesAreMeasured) {
  const int held = run_scenes(true, 20);
  RecordProperty("cluttered_held_of_20", held);
  SUCCEED();
}

}  // namespace
}  // namespace vap
