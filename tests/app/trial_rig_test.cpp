// The lockstep rig (study/trial_rig.hpp): a whole trial of the station's
// flow against the simulated world, recorded as a session that the planner's
// reader loads; the same seeds give the same session; the stop flag and the
// trial timeout end a trial; a hard fault is followed by the reset move over
// the task file's failure cost; the simulated operator does a manual trial.
// And the rig's joystick: the operator's deflections shaped as the joystick
// service shapes them, button holds as press/release edges.
//
// Each trial prints its wall seconds per simulated second (the study's speed).
#include "study/trial_rig.hpp"

#include <SDL.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "operator/population.hpp"
#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"
#include "sim/scene_profile.hpp"
#include "study/rig_joystick.hpp"
#include "teleop/joystick.hpp"

namespace vap::study {
namespace {

namespace fs = std::filesystem;
using planner::Mode;

const std::string kResources = VAP_RESOURCES_DIR;
const std::string kTaskFile = kResources + "/tasks/bin-picking-uncluttered-trial3.yaml";

std::string fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("vap-trial-rig-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

RigConfig rig_config(const std::string& dir, const std::string& profile = "uncluttered") {
  RigConfig c;
  c.task = planner::load_task_file(kTaskFile);
  c.task_path = kTaskFile;
  c.profile = sim::find_scene_profile(sim::bundled_profiles_path(kResources), profile);
  c.session_dir = dir;
  c.condition = "calibration";
  return c;
}

// Every subtask in one mode; the level is the number of autonomous ones
// (all five are switchable in the bin-picking files).
TrialSpec all_in(Mode mode, const planner::Task& task, std::uint64_t scene_seed) {
  TrialSpec s;
  s.plan.assign(task.subtasks.size(), mode);
  s.info.level = mode == Mode::Autonomous ? static_cast<int>(task.subtasks.size()) : 0;
  s.info.planner = "fixed";
  s.scene_seed = scene_seed;
  return s;
}

simop::Subject subject() { return simop::draw_population(7, 1).front(); }

std::vector<nlohmann::json> read_events(const std::string& dir) {
  std::ifstream in(dir + "/events.jsonl");
  std::vector<nlohmann::json> out;
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

std::vector<nlohmann::json> of_kind(const std::vector<nlohmann::json>& events, const std::string& kind) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& e : events) {
    if (e.at("event") == kind) out.push_back(e);
  }
  return out;
}

void print_speed(const char* what, const TrialResult& r) {
  std::printf(
      "[trial rig] %s: %s after %.1f s simulated, %d modules (%d hard faults); %.1f s wall = %.3f wall s "
      "per simulated s, %.1f s CPU = %.3f CPU s per simulated s%s%s\n",
      what, planner::to_string(r.outcome), r.duration_s, r.modules, r.hard_faults, r.wall_s,
      r.duration_s > 0.0 ? r.wall_s / r.duration_s : 0.0, r.cpu_s, r.duration_s > 0.0 ? r.cpu_s / r.duration_s : 0.0,
      r.reason.empty() ? "" : ": ", r.reason.c_str());
}

TrialResult run_trial(RigConfig config, const TrialSpec& spec, const char* what, std::uint64_t seed = 1) {
  TrialResult r;
  {
    TrialRig rig(std::move(config), subject(), seed);
    r = rig.run_trial(spec);
  }
  print_speed(what, r);
  return r;
}

// The events of a session are well formed whatever happened: one trial, its
// modules each started and then ended (or the trial ended under it), every
// hard fault explained by a note, the trial_end last; and the planner's
// reader loads it with every module run and the recorded duration.
void expect_well_formed_session(const std::string& dir, const TrialResult& r) {
  const std::vector<nlohmann::json> events = read_events(dir);
  ASSERT_GE(events.size(), 3u);
  EXPECT_EQ(events.front().at("event"), "session_start");
  ASSERT_EQ(of_kind(events, "trial_start").size(), 1u);
  std::size_t module_ends = 0;
  std::optional<std::string> open_module;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const nlohmann::json& e = events[i];
    if (e.at("event") == "module_start") {
      EXPECT_FALSE(open_module) << "line " << i + 1;
      open_module = e.at("node");
    } else if (e.at("event") == "module_end") {
      ASSERT_TRUE(open_module) << "line " << i + 1;
      EXPECT_EQ(e.at("node"), *open_module);
      open_module.reset();
      ++module_ends;
      if (e.at("outcome") == "hard_fault") {
        ASSERT_LT(i + 1, events.size());
        EXPECT_EQ(events[i + 1].at("event"), "note");
        EXPECT_EQ(events[i + 1].at("text").get<std::string>().rfind("hard fault: ", 0), 0u);
      }
    }
  }
  EXPECT_EQ(events.back().at("event"), "trial_end");
  EXPECT_EQ(events.back().at("outcome"), planner::to_string(r.outcome));
  // A module still running when the trial ended (stopped, aborted) has no module_end.
  EXPECT_TRUE(static_cast<int>(module_ends) == r.modules || static_cast<int>(module_ends) + 1 == r.modules);

  const planner::SessionData data = planner::read_sessions({dir});
  EXPECT_EQ(data.bad_lines(), 0u);
  ASSERT_EQ(data.trials.size(), 1u);
  EXPECT_EQ(data.trials[0].subject, subject().id);
  EXPECT_EQ(data.trials[0].condition, "calibration");
  EXPECT_EQ(data.trials[0].runs.size(), module_ends);
  EXPECT_EQ(data.trials[0].outcome, r.outcome);
  EXPECT_NEAR(data.trials[0].duration, r.duration_s, 1e-5);
  double modules_s = 0.0;
  for (const planner::ModuleRun& run : data.trials[0].runs) modules_s += run.duration;
  EXPECT_LE(modules_s, data.trials[0].duration + 1e-5);
}

// A fault-free autonomous trial: each of the five subtasks once, selection
// first and the grasp last (the task graph), all autonomous and successful.
void expect_five_autonomous_modules(const std::string& dir) {
  const std::vector<nlohmann::json> events = read_events(dir);
  EXPECT_EQ(of_kind(events, "trial_start").at(0).at("level"), 5);
  const std::vector<nlohmann::json> ends = of_kind(events, "module_end");
  ASSERT_EQ(ends.size(), 5u);
  EXPECT_EQ(ends.front().at("subtask"), "select");
  EXPECT_EQ(ends.back().at("subtask"), "grasp");
  std::vector<std::string> seen;
  for (const nlohmann::json& e : ends) {
    EXPECT_EQ(e.at("mode"), "autonomous");
    EXPECT_EQ(e.at("outcome"), "success");
    EXPECT_GT(e.at("duration").get<double>(), 0.0);  // at least the frame it decided on
    seen.push_back(e.at("subtask"));
  }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen, (std::vector<std::string>{"grasp", "height", "select", "xy", "yaw"}));
}

// In the ideal world (no latency, lag, slip or camera error: the profile of
// SimConfig's defaults) the autonomous pick succeeds at once.
TEST(TrialRig, AllAutonomousTrialInTheIdealWorldRunsTheFiveModulesOnceAndLoadsInThePlanner) {
  const std::string dir = fresh_dir("ideal");
  RigConfig config = rig_config(dir, "ideal");
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, 1);
  const TrialResult r = run_trial(std::move(config), spec, "all autonomous, ideal, scene 1");
  ASSERT_EQ(r.outcome, planner::TrialOutcome::Success) << r.reason;
  EXPECT_EQ(r.reason, "");
  expect_well_formed_session(dir, r);
  expect_five_autonomous_modules(dir);
  fs::remove_all(dir);
}

// On the uncluttered profile (latency, lag, slip, camera error) scene 1 is
// picked without a fault; the session is well formed and loads.
TEST(TrialRig, AllAutonomousTrialOnTheUnclutteredProfileRecordsFiveModulesAndLoadsInThePlanner) {
  const std::string dir = fresh_dir("auto");
  RigConfig config = rig_config(dir);
  config.max_trial_s = 40.0;
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, 1);
  const TrialResult r = run_trial(std::move(config), spec, "all autonomous, uncluttered, scene 1");
  expect_well_formed_session(dir, r);
  ASSERT_EQ(r.outcome, planner::TrialOutcome::Success) << r.reason;
  expect_five_autonomous_modules(dir);
  fs::remove_all(dir);
}

// The events without the one wall-clock field (session_start's `wall`).
std::vector<nlohmann::json> simulated_events(const std::string& dir) {
  std::vector<nlohmann::json> events = read_events(dir);
  for (nlohmann::json& e : events) e.erase("wall");
  return events;
}

std::vector<nlohmann::json> run_once(const std::string& name, std::uint64_t scene_seed) {
  const std::string dir = fresh_dir(name);
  RigConfig config = rig_config(dir);
  config.max_trial_s = 15.0;  // long enough for faults, resets and the trial's end
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, scene_seed);
  run_trial(std::move(config), spec, name.c_str(), 3);
  std::vector<nlohmann::json> events = simulated_events(dir);
  fs::remove_all(dir);
  return events;
}

TEST(TrialRig, SameSeedsGiveTheSameEventsAndAnotherSceneOthers) {
  const std::vector<nlohmann::json> a = run_once("same-a", 2);
  const std::vector<nlohmann::json> b = run_once("same-b", 2);
  const std::vector<nlohmann::json> c = run_once("other", 4);
  ASSERT_GT(a.size(), 3u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);  // the times differ at least: another scene is another trial
}

TEST(TrialRig, StopFlagAbortsTheTrialAndTheAbortIsRecorded) {
  const std::string dir = fresh_dir("stop");
  std::atomic<bool> stop{true};
  RigConfig config = rig_config(dir);
  config.stop = &stop;
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, 1);
  const TrialResult r = run_trial(std::move(config), spec, "stop flag set");
  EXPECT_EQ(r.outcome, planner::TrialOutcome::Aborted);
  EXPECT_LE(r.duration_s, 1.0 / 30.0 + 1e-6);  // at the first tick
  const std::vector<nlohmann::json> events = read_events(dir);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().at("event"), "trial_end");
  EXPECT_EQ(events.back().at("outcome"), "aborted");
  EXPECT_TRUE(of_kind(events, "module_end").empty());  // the running module has no outcome
  fs::remove_all(dir);
}

TEST(TrialRig, TrialTimeoutStopsTheTrialAsAFailureAtTheLimit) {
  const std::string dir = fresh_dir("timeout");
  RigConfig config = rig_config(dir);
  config.max_trial_s = 2.0;  // shorter than the autonomous pick
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, 1);
  const TrialResult r = run_trial(std::move(config), spec, "2 s limit");
  EXPECT_EQ(r.outcome, planner::TrialOutcome::Failure);
  EXPECT_NE(r.reason.find("timeout"), std::string::npos) << r.reason;
  EXPECT_NEAR(r.duration_s, 2.0, 1.0 / 30.0 + 1e-6);  // stopped at the first tick past the limit
  const planner::SessionData data = planner::read_sessions({dir});
  ASSERT_EQ(data.trials.size(), 1u);
  EXPECT_EQ(data.trials[0].outcome, planner::TrialOutcome::Failure);
  fs::remove_all(dir);
}

// The task file's cost of a failed autonomous grasp: the reset's.
double autonomous_grasp_failure_cost(const planner::Task& task) {
  return task.nodes[static_cast<std::size_t>(task.node_index("n_grasp"))]
      .groups.front()
      .on_failure[static_cast<std::size_t>(planner::index_of(Mode::Autonomous))]
      .cost;
}

// Every grasp slips (the ideal world with a certain slip during the lift):
// the autonomous grasp is a hard fault, the executive goes back to S paying the task's reset cost,
// and the rig's reset move takes exactly that long between the failed
// module's end and the next module's start.
TEST(TrialRig, HardFaultIsFollowedByTheResetMoveOverTheFailureCost) {
  const std::string dir = fresh_dir("fault");
  RigConfig config = rig_config(dir, "ideal");
  config.profile.world.slip.base_probability = 1.0;
  config.max_trial_s = 20.0;
  const planner::Task task = config.task;
  const double reset_cost = autonomous_grasp_failure_cost(task);
  const TrialResult r = run_trial(std::move(config), all_in(Mode::Autonomous, task, 1), "every grasp slips");
  EXPECT_GE(r.hard_faults, 1);
  EXPECT_NE(r.outcome, planner::TrialOutcome::Success);
  const std::vector<nlohmann::json> events = read_events(dir);
  bool checked = false;
  for (std::size_t i = 0; i + 2 < events.size() && !checked; ++i) {
    if (events[i].at("event") != "module_end" || events[i].at("outcome") != "hard_fault") continue;
    EXPECT_EQ(events[i + 1].at("event"), "note");  // why, at once
    EXPECT_EQ(events[i + 1].at("t"), events[i].at("t"));
    const nlohmann::json& next = events[i + 2];
    ASSERT_EQ(next.at("event"), "module_start");
    EXPECT_EQ(next.at("subtask"), "select");  // back at S: the whole process again
    EXPECT_NEAR(next.at("t").get<double>() - events[i].at("t").get<double>(), reset_cost, 1e-5);
    checked = true;
  }
  EXPECT_TRUE(checked) << "no hard fault followed by another module";
  // After a failed run the robot's selection passes over the object it
  // failed on: the next run's grasp slips on another one (the notes name it).
  std::vector<std::string> slipped;
  for (const nlohmann::json& e : events) {
    const std::string text = e.value("text", "");
    const std::size_t at = text.find("grasp failed: object ");
    if (e.at("event") == "note" && at != std::string::npos) slipped.push_back(text.substr(at + 21, 3));
  }
  ASSERT_GE(slipped.size(), 2u);
  EXPECT_NE(slipped[0], slipped[1]);
  fs::remove_all(dir);
}

// With restart_scene `new` every reset move is followed by a new scene,
// noted with the seed the run's number gives (so it can be replayed), before
// the next module starts and without time of its own: the restart still
// takes exactly the failure's cost.
TEST(TrialRig, WithRestartSceneNewEveryRestartLaysTheBinOutAgain) {
  const std::string dir = fresh_dir("relaid");
  RigConfig config = rig_config(dir, "ideal");
  config.profile.world.slip.base_probability = 1.0;
  config.max_trial_s = 20.0;
  config.restart_scene = RestartScene::New;
  const TrialSpec spec = all_in(Mode::Autonomous, config.task, 5);
  const double reset_cost = autonomous_grasp_failure_cost(config.task);
  const TrialResult r = run_trial(std::move(config), spec, "every grasp slips, new scenes");
  ASSERT_GE(r.hard_faults, 2);
  const std::vector<nlohmann::json> events = read_events(dir);
  int run = 1;
  for (std::size_t i = 0; i + 3 < events.size(); ++i) {
    if (events[i].at("event") != "module_end" || events[i].at("outcome") != "hard_fault") continue;
    ++run;
    EXPECT_EQ(events[i + 1].value("text", "").rfind("hard fault: ", 0), 0u) << events[i + 1];
    const nlohmann::json& relaid = events[i + 2];
    EXPECT_EQ(relaid.value("text", ""), "scene laid out again for run " + std::to_string(run) + ": scene seed " +
                                            std::to_string(relaid_scene_seed(spec.scene_seed, run)));
    const nlohmann::json& next = events[i + 3];
    ASSERT_EQ(next.at("event"), "module_start");
    EXPECT_EQ(next.at("subtask"), "select");
    EXPECT_NEAR(next.at("t").get<double>() - events[i].at("t").get<double>(), reset_cost, 1e-5);
  }
  EXPECT_GE(run, 3);
  EXPECT_NE(relaid_scene_seed(spec.scene_seed, 2), relaid_scene_seed(spec.scene_seed, 3));
  EXPECT_NE(relaid_scene_seed(spec.scene_seed, 2), relaid_scene_seed(spec.scene_seed + 1, 2));
  fs::remove_all(dir);
}

// The simulated operator does every module (thesis §6.1's all-manual
// calibration trials): the trial ends by itself, and the session says how.
TEST(TrialRig, AllManualTrialByTheSimulatedOperatorEndsAndTheEventsSayHow) {
  const std::string dir = fresh_dir("manual");
  RigConfig config = rig_config(dir);
  config.max_trial_s = 180.0;
  TrialSpec spec = all_in(Mode::Manual, config.task, 1);
  spec.practice = 3;
  const TrialResult r = run_trial(std::move(config), spec, "all manual, uncluttered, scene 1");
  EXPECT_EQ(r.reason.find("timeout"), std::string::npos) << r.reason;
  expect_well_formed_session(dir, r);
  const std::vector<nlohmann::json> events = read_events(dir);
  const std::vector<nlohmann::json> ends = of_kind(events, "module_end");
  ASSERT_FALSE(ends.empty());
  for (const nlohmann::json& e : ends) EXPECT_EQ(e.at("mode"), "manual");
  if (r.outcome == planner::TrialOutcome::Success) {
    EXPECT_EQ(ends.back().at("subtask"), "grasp");
    EXPECT_EQ(ends.back().at("outcome"), "success");
  } else {
    EXPECT_EQ(ends.back().at("outcome"), "hard_fault");  // a failure ends at a fault without a way on
  }
  fs::remove_all(dir);
}

// The calibration's branch rotation at the start node: an all-manual plan may
// select first or position first (the task file's second group at S, enabled
// when xy is manual), and rotations 0..3 take select, select, xy, xy first
// (rotation / 2), so that with the lower/rotate choice after it (rotation)
// all four pairs are sampled; without a rotation, the plan's own choice.
TEST(TrialRig, TheBranchRotationChoosesAtTheStartNodeToo) {
  const auto first_node = [](int rotation, Mode mode) {
    const std::string dir = fresh_dir("rotation-" + std::to_string(rotation + 1));
    RigConfig config = rig_config(dir, "ideal");
    config.max_trial_s = 0.2;  // the first module's start is all this test needs
    TrialSpec spec = all_in(mode, config.task, 1);
    spec.branch_rotation = rotation;
    run_trial(std::move(config), spec, "branch rotation");
    const std::vector<nlohmann::json> starts = of_kind(read_events(dir), "module_start");
    fs::remove_all(dir);
    return starts.empty() ? std::string("(none)") : starts.front().at("node").get<std::string>();
  };
  EXPECT_EQ(first_node(0, Mode::Manual), "n_select");
  EXPECT_EQ(first_node(1, Mode::Manual), "n_select");
  EXPECT_EQ(first_node(2, Mode::Manual), "n_xy_manual_first");
  EXPECT_EQ(first_node(3, Mode::Manual), "n_xy_manual_first");
  EXPECT_EQ(first_node(-1, Mode::Manual), "n_select");     // the plan's: the cheaper order under the file's p and cost
  EXPECT_EQ(first_node(2, Mode::Autonomous), "n_select");  // xy autonomous: S has one group
}

TEST(TrialRig, RefusesAFolderThatHoldsASession) {
  const std::string dir = fresh_dir("twice");
  { TrialRig rig(rig_config(dir), subject(), 1); }
  EXPECT_THROW(TrialRig(rig_config(dir), subject(), 1), std::runtime_error);
  fs::remove_all(dir);
}

// Deflections through the default mapping's shaping (teleop/mapping.hpp:
// x deadzone 0.1, y inverted with deadzone 0.1, twist deadzone 0.15).
TEST(TrialRigJoystick, DeflectionsAreShapedAsTheJoystickServiceShapesThem) {
  const teleop::JoystickMapping m;
  EXPECT_EQ(shaped_deflection(0.05, m.x.shaping), 0.0);          // inside the deadzone
  EXPECT_NEAR(shaped_deflection(0.55, m.x.shaping), 0.5, 1e-4);  // (0.55 - 0.1) / 0.9
  EXPECT_NEAR(shaped_deflection(-1.0, m.x.shaping), -1.0, 1e-9);
  EXPECT_NEAR(shaped_deflection(1.0, m.y.shaping), 1.0, 1e-9);  // forward stays +y
  EXPECT_NEAR(shaped_deflection(0.55, m.y.shaping), 0.5, 1e-4);
  EXPECT_EQ(shaped_deflection(0.14, m.twist.shaping), 0.0);
  EXPECT_NEAR(shaped_deflection(0.575, m.twist.shaping), 0.5, 1e-4);  // (0.575 - 0.15) / 0.85
}

// Polls (5 s at most) until the service reads the stick let go.
bool wait_for_release(const teleop::JoystickService& service) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (;;) {
    const teleop::JoystickState s = service.state();
    if (s.x == 0.0 && s.y == 0.0 && s.twist == 0.0 && !s.trigger && !s.gripper_toggle) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST(TrialRigJoystick, HeldButtonsBecomeOnePressAndOneReleaseEach) {
  RigJoystick js;
  const teleop::Clock::time_point t0{};
  simop::OperatorAction a;
  a.trigger = true;
  js.hold(a, t0);
  js.hold(a, t0 + std::chrono::milliseconds(33));  // still held: no new event
  a.trigger = false;
  a.mode_cycle = true;
  js.hold(a, t0 + std::chrono::milliseconds(66));
  const std::vector<teleop::ButtonEvent> ev = js.take_events();
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].button, teleop::Button::kTrigger);
  EXPECT_TRUE(ev[0].pressed);
  EXPECT_EQ(ev[0].stamp, t0);
  EXPECT_EQ(ev[1].button, teleop::Button::kTrigger);
  EXPECT_FALSE(ev[1].pressed);
  EXPECT_EQ(ev[2].button, teleop::Button::kModeCycle);
  EXPECT_TRUE(ev[2].pressed);
  EXPECT_TRUE(js.take_events().empty());
  EXPECT_TRUE(js.state().mode_cycle);
  EXPECT_FALSE(js.state().trigger);
  EXPECT_TRUE(js.state().connected);
  EXPECT_EQ(js.state().stamp, t0 + std::chrono::milliseconds(66));
}

// The ROS mode's hands: the operator's SDL virtual joystick read through the
// real JoystickService gives the same shaped state as RigJoystick, for a
// shaped, an inverted (y) and a twist axis, and the held buttons.
TEST(TrialRigJoystick, OperatorStickThroughTheJoystickServiceReadsAsTheRigJoystick) {
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_JOYSTICK), 0) << SDL_GetError();
  if (SDL_NumJoysticks() != 0) {
    SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
    GTEST_SKIP() << "a joystick is attached; the operator's stick must be device 0";
  }
  {
    OperatorStick stick;
    teleop::JoystickService service(teleop::JoystickMapping{});
    simop::OperatorAction a;
    a.x = 0.55;
    a.y = 0.8;
    a.twist = -0.575;
    a.trigger = true;
    a.gripper_toggle = true;
    stick.hold(a);
    RigJoystick rig;
    rig.hold(a, teleop::Clock::now());
    const teleop::JoystickState want = rig.state();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    teleop::JoystickState got = service.state();
    while ((got.x != want.x || got.y != want.y || got.twist != want.twist || !got.trigger) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      got = service.state();
    }
    EXPECT_TRUE(got.connected);
    EXPECT_DOUBLE_EQ(got.x, want.x);
    EXPECT_DOUBLE_EQ(got.y, want.y);
    EXPECT_DOUBLE_EQ(got.twist, want.twist);
    EXPECT_NEAR(got.y, (0.8 - 0.1) / 0.9, 1e-4);  // the inverted axis reads forward as +y
    EXPECT_TRUE(got.trigger);
    EXPECT_TRUE(got.gripper_toggle);
    EXPECT_FALSE(got.mode_cycle);
    stick.release();
    ASSERT_TRUE(wait_for_release(service));
  }
  SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
}

}  // namespace
}  // namespace vap::study
