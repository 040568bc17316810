// TrialRunner without ROS or widgets: a real control loop over a scripted
// joystick and a recording sink, stepped by hand on a scripted clock; link
// snapshots scripted (the robot's roll follows the roll rate that was sent).
// Each test names the behaviour of the station before the runner existed that
// it catches.
#include "station/trial_runner.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "planner/task_loader.hpp"
#include "teleop/safety.hpp"

namespace {

using namespace std::chrono_literals;
using vap::app::EstopChoice;
using vap::app::LinkSnapshot;
using vap::app::TrialRunner;
using vap::planner::Mode;
using vap::planner::ModuleOutcome;
using vap::planner::Phase;
using vap::teleop::Button;
using vap::teleop::Clock;

constexpr double kPi = 3.14159265358979323846;

// xy_positioning, then yaw_rotation; a hard fault ends the trial (no goto).
const char* const kTask = R"(format: vap-task/1
name: runner-test
cost_unit: s
subtasks:
  - id: xy
    behavior: xy_positioning
    autonomous: {p: 0.7, cost: 2.8}
    manual:     {p: 0.5, cost: 3.2}
  - id: yaw
    behavior: yaw_rotation
    autonomous: {p: 0.9, cost: 4.9}
    manual:     {p: 0.8, cost: 4.3}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_xy}]
    - id: n_xy
      subtask: xy
      next: [{to: n_yaw}]
      on_failure: {cost: 3}
    - id: n_yaw
      subtask: yaw
      next: [{to: G}]
      on_failure: {cost: 3}
    - id: G
)";

class ScriptedStick : public vap::teleop::JoystickInput {
 public:
  ScriptedStick() {
    state_.connected = true;
    state_.device_name = "scripted";
    state_.connection = 1;
  }
  vap::teleop::JoystickState state() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return state_;
  }
  std::vector<vap::teleop::ButtonEvent> take_events() override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(events_, {});
  }
  void press(Button b, Clock::time_point t) {
    const std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back({b, true, t});
    events_.push_back({b, false, t});
  }
  void set(const std::function<void(vap::teleop::JoystickState&)>& change) {
    const std::lock_guard<std::mutex> lock(mutex_);
    change(state_);
  }

 private:
  mutable std::mutex mutex_;
  vap::teleop::JoystickState state_;
  std::vector<vap::teleop::ButtonEvent> events_;
};

class Sink : public vap::teleop::CommandSink {
 public:
  void send(const vap::teleop::MotionCommand& c) override { commands.push_back(c); }
  std::vector<vap::teleop::MotionCommand> commands;
};

// What the runner records, one string per call.
class Capture : public vap::app::TrialRecording {
 public:
  void record(const vap::planner::ExecutiveEvent& e) override {
    std::string line = vap::planner::event_name(e);
    if (const auto* m = std::get_if<vap::planner::ModuleEndEvent>(&e))
      line += " " + m->subtask + " " + to_string(m->outcome);
    if (const auto* t = std::get_if<vap::planner::TrialEndEvent>(&e)) line += std::string(" ") + to_string(t->outcome);
    lines.push_back(line);
  }
  void estop(bool engaged, const std::string& source) override {
    lines.push_back(std::string("estop ") + (engaged ? "engaged " : "released ") + source);
  }
  void estop_resolved(int trial, const std::string& choice) override {
    lines.push_back("estop_resolved " + std::to_string(trial) + " " + choice);
  }
  void note(const std::string& text) override { lines.push_back("note " + text); }
  bool failed() const override { return failed_; }
  bool has(const std::string& line) const { return std::find(lines.begin(), lines.end(), line) != lines.end(); }
  std::vector<std::string> lines;
  bool failed_ = false;
};

struct TrialRunnerTest : ::testing::Test {
  void SetUp() override {
    link.link_up = true;
    link.camera = vap::vision::CameraIntrinsics{};
    link.robot_roll = 0.3;
    loop.set_link_up(true);
    make(vap::planner::parse_task(kTask, "runner-test.yaml"));
  }
  void make(vap::planner::Task task) {
    runner =
        std::make_unique<TrialRunner>(std::move(task), loop, vap::app::TrialRunnerOptions{}, [this] { return now; });
    runner->set_recording(&capture);
  }
  // Both subtasks in `mode`.
  void plan(Mode mode) { runner->set_plan({mode, mode}, {mode == Mode::Autonomous ? 2 : 0, "vap"}); }
  // One control tick and one runner tick, 20 ms later; the robot's roll
  // follows the roll rate sent (the simulator's convention: roll turns at -wz).
  void step(int n = 1) {
    for (int i = 0; i < n; ++i) {
      now += 20ms;
      stick.set([&](vap::teleop::JoystickState& s) { s.stamp = now; });
      loop.step(now);
      if (link.robot_roll) *link.robot_roll -= sink.commands.back().arm.wz * 0.02;
      runner->tick(link);
    }
  }
  const vap::planner::ExecutiveState& state() const { return runner->executive().state(); }

  ScriptedStick stick;
  Sink sink;
  vap::teleop::ControlLoop loop{vap::teleop::ControlLoopConfig{}, stick, sink};
  Clock::time_point now = Clock::time_point{} + 1000s;
  Capture capture;
  LinkSnapshot link;
  std::unique_ptr<TrialRunner> runner;
};

}  // namespace

// Item 3. Before: the e-stop was recorded (without its source) and the pick
// behaviour kept running; the module was neither paused nor resumable.
TEST_F(TrialRunnerTest, EstopPausesTheAutonomousModuleAndRecordsItsSource) {
  plan(Mode::Autonomous);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  ASSERT_TRUE(runner->pick_status() && runner->pick_status()->running);
  stick.press(Button::kEstop, now);
  step();
  EXPECT_TRUE(capture.has("estop engaged joystick"));
  EXPECT_TRUE(runner->pick_status()->paused);
  EXPECT_TRUE(runner->view().paused);
  EXPECT_FALSE(runner->view().awaiting_choice);  // still engaged
  EXPECT_EQ(state().phase, Phase::Running);
  EXPECT_EQ(state().module_runs, 1);
  // The choices wait for the reset.
  EXPECT_FALSE(runner->resolve(EstopChoice::kResume));
  EXPECT_FALSE(runner->resume());
}

// Item 3 + 4. Before: a reset let the running goal move at once, and nothing
// asked the operator.
TEST_F(TrialRunnerTest, AfterTheResetNothingMovesUntilTheOperatorResumes) {
  plan(Mode::Autonomous);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  loop.engage_estop(vap::teleop::EstopSource::kKey);
  step();
  ASSERT_TRUE(loop.reset_estop());
  step(10);
  EXPECT_TRUE(capture.has("estop engaged key"));
  const vap::app::TrialView v = runner->view();
  EXPECT_TRUE(v.paused);
  EXPECT_TRUE(v.awaiting_choice);
  EXPECT_NE(v.pause_reason.find("Resume"), std::string::npos) << v.pause_reason;
  EXPECT_TRUE(runner->pick_status()->paused);  // the runner did not resume by itself
  EXPECT_TRUE(loop.status().awaiting_resume);
  ASSERT_TRUE(runner->resume());
  EXPECT_TRUE(capture.has("estop_resolved 1 resume"));
  EXPECT_FALSE(runner->pick_status()->paused);
  EXPECT_FALSE(loop.status().awaiting_resume);
  EXPECT_FALSE(runner->view().paused);
  EXPECT_EQ(state().module_runs, 1);  // the same module goes on
}

// Item 3. Before: an e-stop in a module ended as a timeout recorded as a
// hard fault, or as a "success"; the operator had no say.
TEST_F(TrialRunnerTest, MarkFailedEndsThePausedModuleAsAHardFault) {
  plan(Mode::Autonomous);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  loop.engage_estop();
  step();
  ASSERT_TRUE(loop.reset_estop());
  step();
  ASSERT_TRUE(runner->resolve(EstopChoice::kFail));
  EXPECT_TRUE(capture.has("estop_resolved 1 fail"));
  EXPECT_TRUE(capture.has("module_end xy hard_fault"));
  EXPECT_EQ(state().phase, Phase::Ended);
  EXPECT_EQ(state().outcome, vap::planner::TrialOutcome::Failure);
}

TEST_F(TrialRunnerTest, AbortChoiceAbortsTheTrial) {
  plan(Mode::Manual);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  loop.engage_estop();
  step();
  ASSERT_TRUE(loop.reset_estop());
  step();
  ASSERT_TRUE(runner->resolve(EstopChoice::kAbort));
  EXPECT_TRUE(capture.has("estop_resolved 1 abort"));
  EXPECT_EQ(state().outcome, vap::planner::TrialOutcome::Aborted);
  EXPECT_FALSE(loop.status().awaiting_resume);
}

// Item 3. Before: the trigger (kConfirm) and S under an e-stop ended the
// manual module as a success.
TEST_F(TrialRunnerTest, TriggerAndReportsAreIgnoredWhilePaused) {
  plan(Mode::Manual);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  loop.engage_estop();
  step();
  stick.press(Button::kTrigger, now);
  step();
  runner->report(ModuleOutcome::Success);
  EXPECT_EQ(state().module_runs, 1);
  EXPECT_EQ(state().phase, Phase::Running);
  EXPECT_FALSE(runner->view().can_report);
}

// Item 3 (docs/sessions.md: paused time is not part of the duration). Before: the
// trial clock ran through the e-stop.
TEST_F(TrialRunnerTest, PausedTimeIsNotCountedInTheTrialClock) {
  plan(Mode::Manual);
  ASSERT_EQ(runner->start_trial(), "");
  step(50);  // 1 s
  loop.engage_estop();
  step(500);  // 10 s paused
  ASSERT_TRUE(loop.reset_estop());
  step();
  ASSERT_TRUE(runner->resume());
  step(49);
  EXPECT_NEAR(runner->view().elapsed_s, 2.0, 0.05);
  runner->abort_trial();
  EXPECT_NEAR(runner->view().elapsed_s, 2.0, 0.05);
}

// Item 4. Before: when the link came back the running goal moved at once.
TEST_F(TrialRunnerTest, AutonomyHeldAfterALinkLossPausesTheModuleUntilResume) {
  plan(Mode::Autonomous);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  loop.set_link_up(false);
  link.link_up = false;
  step(5);
  loop.set_link_up(true);
  link.link_up = true;
  step(5);
  ASSERT_TRUE(loop.status().awaiting_resume);
  EXPECT_TRUE(runner->view().paused);
  EXPECT_TRUE(runner->pick_status()->paused);
  EXPECT_TRUE(capture.lines.end() == std::find_if(capture.lines.begin(), capture.lines.end(), [](const std::string& l) {
                return l.rfind("estop", 0) == 0;
              }));  // not an e-stop
  ASSERT_TRUE(runner->resume());
  EXPECT_FALSE(runner->view().paused);
  EXPECT_FALSE(runner->pick_status()->paused);
  EXPECT_FALSE(loop.status().awaiting_resume);
}

// Item 8. Before: "Use session estimates" replaced the executive under the
// running trial, which never ended.
TEST_F(TrialRunnerTest, ATaskReplacedDuringATrialTakesEffectAtItsEnd) {
  plan(Mode::Manual);
  int replaced = 0;
  runner->set_listener({nullptr, [&] { ++replaced; }});
  ASSERT_EQ(runner->start_trial(), "");
  step();
  std::string text = kTask;
  text.replace(text.find("name: runner-test"), 17, "name: runner-test-2");
  EXPECT_FALSE(runner->replace_task(vap::planner::parse_task(text, "b.yaml")));
  EXPECT_TRUE(runner->task_change_pending());
  EXPECT_EQ(runner->task().name, "runner-test");
  EXPECT_EQ(state().phase, Phase::Running);
  runner->report(ModuleOutcome::Success);
  EXPECT_EQ(state().module_runs, 2);  // the same executive goes on
  EXPECT_EQ(replaced, 0);
  runner->report(ModuleOutcome::Success);
  EXPECT_EQ(replaced, 1);
  EXPECT_EQ(runner->task().name, "runner-test-2");
  EXPECT_EQ(runner->executive().task().name, "runner-test-2");
  EXPECT_FALSE(runner->task_change_pending());
}

// Item 11. Before: with the recorder stopped (full disk) trials went on
// starting, unrecorded, without a word.
TEST_F(TrialRunnerTest, AStoppedRecorderRefusesNewTrialsUntilTheExperimenterSaysGoOn) {
  plan(Mode::Manual);
  capture.failed_ = true;
  EXPECT_NE(runner->start_trial().find("recording has stopped"), std::string::npos);
  EXPECT_EQ(state().phase, Phase::Idle);
  runner->continue_without_recording();
  ASSERT_EQ(runner->start_trial(), "");
  EXPECT_TRUE(runner->view().unrecorded);
  EXPECT_NE(runner->view().strip_prompt.find("NOT RECORDED"), std::string::npos);
  runner->abort_trial();
  // Recording works again (a new session): trials start, recorded.
  capture.failed_ = false;
  runner->set_recording(&capture);
  EXPECT_EQ(runner->start_trial(), "");
  EXPECT_FALSE(runner->view().unrecorded);
}

// Item 13. Before: the HUD said "Robot: centring over the object" while the
// motion was zeroed (no joystick).
TEST_F(TrialRunnerTest, TheHudPromptSaysWhyTheRobotIsHeld) {
  plan(Mode::Autonomous);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  const std::string moving = runner->view().hud_prompt;
  // What the pick runner does on its frames: an autonomous command (fresh).
  vap::teleop::AutonomousCommand c;
  c.arm.vx = 0.05;
  c.vision_stamp = now + 20ms;
  loop.set_autonomous(c);
  stick.set([](vap::teleop::JoystickState& s) {
    s.connected = false;
    s.device_name.clear();
  });
  step();
  const std::uint32_t zeroed = loop.status().last.zero_reasons;
  ASSERT_NE(zeroed & vap::teleop::kZeroJoystickLost, 0u);
  const std::string prompt = runner->view().hud_prompt;
  EXPECT_EQ(prompt.find("centring"), std::string::npos) << prompt;
  EXPECT_NE(prompt.find(vap::teleop::zero_reason_text(zeroed)), std::string::npos) << prompt;
  EXPECT_NE(prompt, moving);
}

// Item 9 (thesis fig. 2.7). Before: begin_yaw_selection was never called and
// kYawConfirmed was ignored.
TEST_F(TrialRunnerTest, TheYawGestureTurnsTheRollToTheConfirmedAngle) {
  plan(Mode::Manual);
  ASSERT_EQ(runner->start_trial(), "");
  runner->report(ModuleOutcome::Success);  // xy done: the yaw module runs
  ASSERT_EQ(state().module_runs, 2);
  step();
  stick.press(Button::kModeCycle, now);  // hold -> ARM ROLL
  step();
  stick.press(Button::kModeCycle, now);  // -> YAW SELECT
  step(2);
  ASSERT_EQ(loop.status().mode, vap::teleop::ControlMode::kYawSelect);
  ASSERT_TRUE(loop.status().yaw_proposal_rad.has_value());
  EXPECT_DOUBLE_EQ(*loop.status().yaw_proposal_rad, 0.0);            // starts on the fingers' line
  stick.set([](vap::teleop::JoystickState& s) { s.twist = -0.5; });  // anticlockwise
  step(25);
  stick.set([](vap::teleop::JoystickState& s) { s.twist = 0.0; });
  step();
  const double proposal = *loop.status().yaw_proposal_rad;
  ASSERT_GT(proposal, 0.1);
  ASSERT_LT(proposal, kPi / 2);
  const double roll0 = *link.robot_roll;
  stick.press(Button::kTrigger, now);
  step();
  EXPECT_EQ(state().module_runs, 2);  // the trigger confirms the angle, not the module
  bool turned = false;
  for (int i = 0; i < 500 && state().phase == Phase::Running; ++i) {
    step();
    turned = turned || (sink.commands.back().source == vap::teleop::CommandSource::kAutonomous &&
                        sink.commands.back().arm.wz < 0.0);
  }
  EXPECT_TRUE(turned);
  EXPECT_EQ(state().phase, Phase::Ended);
  EXPECT_EQ(state().outcome, vap::planner::TrialOutcome::Success);
  EXPECT_NEAR(*link.robot_roll, roll0 + proposal, 2.0 * kPi / 180.0);
  EXPECT_FALSE(loop.status().autonomous);  // handed back
}

// The arm pose of the link snapshot reaches the autonomous goal: the lift is
// judged by how far the arm rose, not by what was sent. An arm that rises with
// the commands completes the grasp; one that stays where it is (blocked, or
// lagging without end) never "lifts", however long the lift is commanded.
TEST_F(TrialRunnerTest, TheAutonomousLiftIsJudgedByTheArmPoseOfTheLink) {
  const char* const grasp_task = R"(format: vap-task/1
name: grasp-test
cost_unit: s
subtasks:
  - id: grasp
    behavior: grasp_lift
    autonomous: {p: 0.9, cost: 2.0}
    manual:     {p: 0.8, cost: 4.0}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_grasp}]
    - id: n_grasp
      subtask: grasp
      next: [{to: G}]
      on_failure: {cost: 3}
    - id: G
)";
  for (const bool arm_follows : {true, false}) {
    SCOPED_TRACE(arm_follows ? "the arm rises" : "the arm stays");
    make(vap::planner::parse_task(grasp_task, "grasp-test.yaml"));
    runner->set_plan({Mode::Autonomous}, {1, "vap"});
    link.arm_pose = vap::behaviors::ArmPoseSample{0.1, 0.0, 0.04, 0.3};
    const double z0 = link.arm_pose->z_m;
    ASSERT_EQ(runner->start_trial(), "");
    double stamp_s = 0.0;
    for (int i = 0; i < 1000 && state().phase == Phase::Running; ++i) {
      runner->on_frame({}, {}, stamp_s += 0.02, now);
      step();
      if (arm_follows) link.arm_pose->z_m -= sink.commands.back().arm.vz * 0.02;  // -vz = up
    }
    ASSERT_EQ(state().phase, Phase::Ended);
    if (arm_follows) {
      EXPECT_EQ(state().outcome, vap::planner::TrialOutcome::Success);
      EXPECT_NEAR(link.arm_pose->z_m - z0, vap::behaviors::PickBehaviorConfig{}.lift_m, 0.005);
    } else {
      EXPECT_NE(state().outcome, vap::planner::TrialOutcome::Success);
      EXPECT_NE(runner->last_failure().find("timeout in lift"), std::string::npos) << runner->last_failure();
    }
  }
}

// A trial starts with the gripper open: the last trial left it closed (the
// operator's grasp), the robot's reset opened its own, and a closed command
// at the start would close it again on nothing (a failed grasp, a hard fault
// at the first module).
TEST_F(TrialRunnerTest, ATrialStartsWithTheGripperOpen) {
  plan(Mode::Manual);
  ASSERT_EQ(runner->start_trial(), "");
  step();
  stick.press(Button::kGripperToggle, now);
  step();
  ASSERT_EQ(sink.commands.back().gripper, vap::teleop::Gripper::kClosed);
  runner->abort_trial();
  step();
  EXPECT_EQ(sink.commands.back().gripper, vap::teleop::Gripper::kClosed);  // nothing opens it between trials
  ASSERT_EQ(runner->start_trial(), "");
  step();
  EXPECT_EQ(sink.commands.back().gripper, vap::teleop::Gripper::kOpen);
}
