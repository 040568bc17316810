// Control-loop logic with a scripted joystick (a unit-test double of the
// JoystickInput interface); the SDL-driven tests are in joystick_loop_test.cpp.
#include "teleop/control_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "loop_doubles.hpp"

using namespace vap::teleop;
using namespace std::chrono_literals;

namespace {

using test_support::RecordingSink;
using test_support::ScriptedJoystick;

struct LoopFixture : ::testing::Test {
  ScriptedJoystick joystick;
  RecordingSink sink;
  ControlLoop loop{ControlLoopConfig{}, joystick, sink};
  void SetUp() override {
    joystick.connect(true);
    loop.set_link_up(true);
    loop.set_allowed_modes({ControlMode::kArmXY, ControlMode::kArmZ});
    tick();  // the stick is seen at centre once (safety's reconnection rule)
    loop.take_events();
  }
  MotionCommand tick() {
    loop.step(Clock::now());
    return sink.last();
  }
};

}  // namespace

TEST_F(LoopFixture, ModeButtonCyclesAndTheStickDrivesTheActiveMode) {
  EXPECT_EQ(loop.status().mode, ControlMode::kHold);  // hold kept (it was active and is allowed)
  joystick.set(0.5, 0.0, 0.0);
  EXPECT_TRUE(tick().arm.is_zero());  // hold
  joystick.press(Button::kModeCycle);
  MotionCommand c = tick();
  EXPECT_EQ(loop.status().mode, ControlMode::kArmXY);
  EXPECT_EQ(c.source, CommandSource::kManual);
  EXPECT_DOUBLE_EQ(c.arm.vx, 0.5 * ManualSpeeds{}.arm_xy_mps);
  joystick.press(Button::kModeCycle);
  joystick.set(0.0, 1.0, 0.0);
  c = tick();
  EXPECT_EQ(loop.status().mode, ControlMode::kArmZ);
  EXPECT_DOUBLE_EQ(c.arm.vz, -ManualSpeeds{}.arm_z_mps);
  const std::vector<ControlEvent> events = loop.take_events();
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[events.size() - 2].mode, ControlMode::kArmXY);
  EXPECT_EQ(events.back().mode, ControlMode::kArmZ);
}

TEST_F(LoopFixture, EveryCommandIsStampedAndSequenced) {
  const Clock::time_point before = Clock::now();
  for (int i = 0; i < 5; ++i) tick();
  const std::vector<MotionCommand> all = sink.commands();
  const std::vector<MotionCommand> sent(all.end() - 5, all.end());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(sent[i].sequence, i + 2);  // the fixture's first tick was 1
    EXPECT_GE(sent[i].stamp, before);
    if (i > 0) {
      EXPECT_GE(sent[i].stamp, sent[i - 1].stamp);
    }
  }
  EXPECT_EQ(loop.status().ticks, 6u);
}

TEST_F(LoopFixture, GripperToggleTriggerConfirmAndEstop) {
  joystick.press(Button::kGripperToggle);
  EXPECT_EQ(tick().gripper, Gripper::kClosed);
  joystick.press(Button::kGripperToggle);
  EXPECT_EQ(tick().gripper, Gripper::kOpen);
  joystick.press(Button::kTrigger);
  tick();
  std::vector<ControlEvent> e = loop.take_events();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[2].kind, ControlEvent::Kind::kConfirm);

  loop.set_allowed_modes({ControlMode::kArmXY});
  joystick.press(Button::kModeCycle);
  joystick.set(1.0, 0.0, 0.0);
  EXPECT_FALSE(tick().arm.is_zero());
  joystick.press(Button::kEstop);
  for (int i = 0; i < 3; ++i) {
    const MotionCommand c = tick();
    EXPECT_TRUE(c.arm.is_zero());
    EXPECT_TRUE(c.zero_reasons & kZeroEstop);
  }
  EXPECT_TRUE(loop.status().estop);
  EXPECT_TRUE(loop.reset_estop());
  EXPECT_TRUE(tick().zero_reasons & kZeroAwaitingCentre);  // the stick is still held over
  joystick.set(0.0, 0.0, 0.0);
  tick();
  joystick.set(1.0, 0.0, 0.0);
  EXPECT_FALSE(tick().arm.is_zero());
}

TEST_F(LoopFixture, YawSelectionTurnsWithTheTwistAndTheTriggerConfirmsIt) {
  loop.set_allowed_modes({ControlMode::kYawSelect});
  joystick.press(Button::kModeCycle);
  // Every step at a time of the test's own: ten intervals of exactly 20 ms
  // (a tick at Clock::now() and a second clock reading after it differ by
  // milliseconds on a loaded machine).
  Clock::time_point t = Clock::now();
  loop.step(t);
  ASSERT_EQ(loop.status().mode, ControlMode::kYawSelect);
  loop.begin_yaw_selection(1.0);
  joystick.set(0.0, 0.0, 1.0);
  for (int i = 0; i < 10; ++i) {
    t += 20ms;
    loop.step(t);
    EXPECT_TRUE(sink.last().arm.is_zero());  // the gesture moves nothing
  }
  const double rate = ManualSpeeds{}.yaw_select_radps;
  ASSERT_TRUE(loop.status().yaw_proposal_rad.has_value());
  // Ten 20 ms intervals, the first one from the mode-cycle step.
  const double expected = 1.0 - 10 * 0.020 * rate;
  EXPECT_NEAR(*loop.status().yaw_proposal_rad, expected, 1e-9);
  const double expected_confirmed = *loop.status().yaw_proposal_rad;
  loop.take_events();
  joystick.press(Button::kTrigger);
  loop.step(t + 20ms);
  const std::vector<ControlEvent> e = loop.take_events();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].kind, ControlEvent::Kind::kYawConfirmed);
  EXPECT_DOUBLE_EQ(e[0].yaw_rad, expected_confirmed);  // the trigger is handled before this tick's twist
  EXPECT_FALSE(loop.status().yaw_proposal_rad.has_value());
}

TEST_F(LoopFixture, AutonomousCommandsPassSafetyAndStopWhenVisionGoesStale) {
  AutonomousCommand a;
  a.arm.vx = 1.0;  // faster than V_LIM
  a.gripper = Gripper::kClosed;
  a.vision_stamp = Clock::now();
  a.vision_max_age_s = 10.0;
  loop.set_autonomous(a);
  MotionCommand c = tick();
  EXPECT_EQ(c.source, CommandSource::kAutonomous);
  EXPECT_NEAR(c.arm.vx, 0.40, 1e-12);
  EXPECT_EQ(c.gripper, Gripper::kClosed);
  a.vision_stamp = Clock::now() - 20s;
  loop.set_autonomous(a);
  c = tick();
  EXPECT_TRUE(c.arm.is_zero());
  EXPECT_TRUE(c.zero_reasons & kZeroVisionStale);
  loop.set_autonomous(std::nullopt);
  EXPECT_EQ(tick().source, CommandSource::kHold);
}

TEST_F(LoopFixture, LinkDownAndStaleJoystickGiveZero) {
  loop.set_allowed_modes({ControlMode::kArmXY});
  joystick.press(Button::kModeCycle);
  joystick.set(1.0, 0.0, 0.0);
  EXPECT_FALSE(tick().arm.is_zero());
  loop.set_link_up(false);
  EXPECT_TRUE(tick().zero_reasons & kZeroLinkDown);
  loop.set_link_up(true);
  joystick.freeze_stamp(Clock::now() - 1s);  // the joystick service stopped refreshing
  const MotionCommand c = tick();
  EXPECT_TRUE(c.arm.is_zero());
  EXPECT_TRUE(c.zero_reasons & kZeroJoystickStale);
}

TEST(ControlLoopThread, RunsAtItsRateAndStopsCleanly) {
  ScriptedJoystick joystick;
  joystick.connect(true);
  RecordingSink sink;
  ControlLoopConfig config;
  config.rate_hz = 200.0;
  ControlLoop loop(config, joystick, sink);
  loop.start();
  EXPECT_TRUE(loop.running());
  const Clock::time_point deadline = Clock::now() + 5s;
  while (sink.commands().size() < 20 && Clock::now() < deadline) std::this_thread::sleep_for(5ms);
  loop.stop();
  EXPECT_FALSE(loop.running());
  const std::size_t sent = sink.commands().size();
  ASSERT_GE(sent, 20u);
  std::this_thread::sleep_for(30ms);
  EXPECT_EQ(sink.commands().size(), sent);  // nothing after stop
  const TickStats stats = loop.tick_stats();
  EXPECT_EQ(stats.ticks + 1, sent);  // every tick, then the final zero
  EXPECT_GE(stats.max_late_ms, stats.p50_late_ms);
}

TEST(ControlLoopConfig, ValidationNamesTheKey) {
  ScriptedJoystick joystick;
  RecordingSink sink;
  ControlLoopConfig config;
  config.rate_hz = 0.0;
  try {
    ControlLoop loop(config, joystick, sink);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate_hz"), std::string::npos);
  }
  config = {};
  config.safety.v_lim_mps = -1.0;
  EXPECT_THROW(ControlLoop(config, joystick, sink), std::invalid_argument);
}

namespace {

// An autonomous command moving the arm at `vx`, computed from vision captured
// at `vision` (valid for 10 s), commanding the gripper when `gripper` is set.
AutonomousCommand autonomous_arm(double vx, Clock::time_point vision, std::optional<Gripper> gripper = {}) {
  AutonomousCommand a;
  a.arm.vx = vx;
  a.gripper = gripper;
  a.vision_stamp = vision;
  a.vision_max_age_s = 10.0;
  return a;
}

std::size_t count_kind(const std::vector<ControlEvent>& events, ControlEvent::Kind kind) {
  return static_cast<std::size_t>(
      std::count_if(events.begin(), events.end(), [kind](const ControlEvent& e) { return e.kind == kind; }));
}

}  // namespace

// While the e-stop is latched the gripper holds its state: the toggle button
// does nothing (no event) and neither does the autonomous command's gripper,
// which stays ignored after the reset until the operator resumes.
TEST_F(LoopFixture, EstopFreezesTheGripper) {
  joystick.press(Button::kGripperToggle);
  ASSERT_EQ(tick().gripper, Gripper::kClosed);
  loop.engage_estop();
  loop.take_events();
  joystick.press(Button::kGripperToggle);
  EXPECT_EQ(tick().gripper, Gripper::kClosed);
  EXPECT_EQ(count_kind(loop.take_events(), ControlEvent::Kind::kGripperToggled), 0u);

  loop.set_autonomous(autonomous_arm(0.05, Clock::now(), Gripper::kOpen));
  EXPECT_EQ(tick().gripper, Gripper::kClosed);
  EXPECT_EQ(loop.status().gripper, Gripper::kClosed);
  ASSERT_TRUE(loop.reset_estop());
  EXPECT_EQ(tick().gripper, Gripper::kClosed);  // awaiting resume: the module's gripper waits too
  ASSERT_TRUE(loop.resume());
  EXPECT_EQ(tick().gripper, Gripper::kOpen);
}

// The module's gripper waits with its motion: not while the link is down (it
// would act at the link's return), not before the resume; stale vision alone
// does not hold it.
TEST_F(LoopFixture, ModuleGripperActsOnlyWhenItsMotionMay) {
  loop.set_autonomous(autonomous_arm(0.05, Clock::now(), Gripper::kClosed));
  loop.set_link_up(false);
  EXPECT_EQ(tick().gripper, Gripper::kOpen);
  loop.set_link_up(true);
  const MotionCommand back = tick();
  ASSERT_EQ(back.zero_reasons, kZeroAwaitingResume);
  EXPECT_EQ(back.gripper, Gripper::kOpen);
  ASSERT_TRUE(loop.resume());
  EXPECT_EQ(tick().gripper, Gripper::kClosed);
  loop.set_autonomous(autonomous_arm(0.0, Clock::now() - 20s, Gripper::kOpen));
  const MotionCommand stale = tick();
  ASSERT_EQ(stale.zero_reasons, kZeroVisionStale);
  EXPECT_EQ(stale.gripper, Gripper::kOpen);
}

// A stick held over when the e-stop is reset moves nothing until it has been
// seen back at centre.
TEST_F(LoopFixture, HeldStickAtResetMovesNothingUntilCentred) {
  loop.set_allowed_modes({ControlMode::kArmXY});
  joystick.press(Button::kModeCycle);
  joystick.set(0.0, 1.0, 0.0);
  ASSERT_FALSE(tick().arm.is_zero());
  loop.engage_estop(EstopSource::kKey);
  tick();
  ASSERT_TRUE(loop.reset_estop());
  for (int i = 0; i < 5; ++i) {
    const MotionCommand c = tick();
    EXPECT_TRUE(c.arm.is_zero()) << "tick " << i;
    EXPECT_EQ(c.zero_reasons, kZeroAwaitingCentre) << "tick " << i;
  }
  joystick.set(0.0, 0.0, 0.0);
  EXPECT_EQ(tick().zero_reasons, kZeroNone);
  joystick.set(0.0, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(tick().arm.vy, -ManualSpeeds{}.arm_xy_mps);
  EXPECT_TRUE(loop.status().awaiting_resume);  // only autonomous motion waits for resume
}

// A running autonomous goal does not restart at the reset: it waits for the
// operator's resume(), which is refused while the e-stop is latched.
TEST_F(LoopFixture, AutonomousCommandAfterResetWaitsForResume) {
  loop.set_autonomous(autonomous_arm(0.05, Clock::now()));
  ASSERT_DOUBLE_EQ(tick().arm.vx, 0.05);
  loop.engage_estop(EstopSource::kKey);
  EXPECT_TRUE(tick().zero_reasons & kZeroEstop);
  EXPECT_FALSE(loop.resume());
  ASSERT_TRUE(loop.reset_estop());
  EXPECT_TRUE(loop.status().awaiting_resume);
  for (int i = 0; i < 5; ++i) {
    const MotionCommand c = tick();
    EXPECT_TRUE(c.arm.is_zero()) << "tick " << i;
    EXPECT_EQ(c.zero_reasons, kZeroAwaitingResume) << "tick " << i;
  }
  EXPECT_TRUE(loop.resume());
  EXPECT_FALSE(loop.status().awaiting_resume);
  EXPECT_DOUBLE_EQ(tick().arm.vx, 0.05);

  const std::vector<ControlEvent> events = loop.take_events();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, ControlEvent::Kind::kEstopEngaged);
  EXPECT_EQ(events[0].source, EstopSource::kKey);
  EXPECT_EQ(events[1].kind, ControlEvent::Kind::kEstopReset);
}

// With the stick held at the reset, resume() alone is not enough: autonomous
// motion also waits for the stick at centre.
TEST_F(LoopFixture, AutonomousAfterResetAlsoWaitsForTheStickAtCentre) {
  loop.set_autonomous(autonomous_arm(0.05, Clock::now()));
  loop.engage_estop();
  joystick.set(0.7, 0.0, 0.0);
  tick();
  ASSERT_TRUE(loop.reset_estop());
  ASSERT_TRUE(loop.resume());
  EXPECT_EQ(tick().zero_reasons, kZeroAwaitingCentre);
  joystick.set(0.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(tick().arm.vx, 0.05);
}

TEST_F(LoopFixture, EstopEventsNameTheirSourceAndAResetIsReportedOnce) {
  joystick.press(Button::kEstop);
  tick();
  loop.engage_estop(EstopSource::kTopic);  // already latched: no second event
  EXPECT_TRUE(loop.reset_estop());
  EXPECT_TRUE(loop.reset_estop());  // nothing latched: succeeds, no event
  loop.engage_estop(EstopSource::kSignal);
  const std::vector<ControlEvent> events = loop.take_events();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].kind, ControlEvent::Kind::kEstopEngaged);
  EXPECT_EQ(events[0].source, EstopSource::kJoystick);
  EXPECT_EQ(events[1].kind, ControlEvent::Kind::kEstopReset);
  EXPECT_EQ(events[2].kind, ControlEvent::Kind::kEstopEngaged);
  EXPECT_EQ(events[2].source, EstopSource::kSignal);
  EXPECT_STREQ(estop_source_name(EstopSource::kSignal), "signal");
}

// The link dropping during autonomy stops it; its return does not restart it
// until the operator resumes, even when the drop fell between two ticks.
TEST_F(LoopFixture, LinkBackDuringAutonomyWaitsForResume) {
  loop.set_autonomous(autonomous_arm(0.05, Clock::now()));
  ASSERT_DOUBLE_EQ(tick().arm.vx, 0.05);
  loop.set_link_up(false);
  EXPECT_TRUE(tick().zero_reasons & kZeroLinkDown);
  loop.set_link_up(true);
  EXPECT_EQ(tick().zero_reasons, kZeroAwaitingResume);
  EXPECT_TRUE(loop.status().awaiting_resume);
  ASSERT_TRUE(loop.resume());
  EXPECT_DOUBLE_EQ(tick().arm.vx, 0.05);

  loop.set_link_up(false);  // a drop shorter than a tick
  loop.set_link_up(true);
  EXPECT_TRUE(tick().zero_reasons & kZeroLinkDown);
  EXPECT_EQ(tick().zero_reasons, kZeroAwaitingResume);
}

// The first link-up after start is not the end of a stop: scripted autonomous
// trials run without a resume.
TEST(ControlLoopRearm, FirstLinkUpNeedsNoResume) {
  ScriptedJoystick joystick;
  joystick.connect(true);
  RecordingSink sink;
  ControlLoop loop(ControlLoopConfig{}, joystick, sink);
  loop.set_autonomous(autonomous_arm(0.05, Clock::now()));
  loop.step(Clock::now());
  EXPECT_TRUE(sink.last().zero_reasons & kZeroLinkDown);
  loop.set_link_up(true);
  loop.step(Clock::now());
  EXPECT_DOUBLE_EQ(sink.last().arm.vx, 0.05);
  EXPECT_FALSE(loop.status().awaiting_resume);
}

// stop() leaves the robot with zero motion: one final command after the
// thread ended, the gripper as it was, and nothing more on a second stop().
TEST(ControlLoopThread, StopSendsOneFinalZero) {
  ScriptedJoystick joystick;
  joystick.connect(true);
  RecordingSink sink;
  ControlLoop loop(ControlLoopConfig{}, joystick, sink);
  loop.set_link_up(true);
  loop.set_autonomous(autonomous_arm(0.05, Clock::now(), Gripper::kClosed));
  loop.start();
  const Clock::time_point deadline = Clock::now() + 5s;
  while ((sink.size() == 0 || sink.last().arm.vx == 0.0) && Clock::now() < deadline) std::this_thread::sleep_for(5ms);
  loop.stop();
  ASSERT_GE(sink.size(), 2u);
  const std::vector<MotionCommand> sent = sink.commands();
  ASSERT_DOUBLE_EQ(sent[sent.size() - 2].arm.vx, 0.05);  // moving until the end
  const MotionCommand& final = sent.back();
  EXPECT_TRUE(final.arm.is_zero());
  EXPECT_TRUE(final.base.is_zero());
  EXPECT_EQ(final.gripper, Gripper::kClosed);
  EXPECT_EQ(final.zero_reasons, kZeroShutdown);
  EXPECT_EQ(final.sequence, sent[sent.size() - 2].sequence + 1);
  EXPECT_EQ(
      std::count_if(sent.begin(), sent.end(), [](const MotionCommand& c) { return c.zero_reasons & kZeroShutdown; }),
      1);
  loop.stop();
  EXPECT_EQ(sink.size(), sent.size());
}

// An exit path without the thread sends the final zero itself, once; neither
// a repeated call nor stop() nor the destructor sends another while it is the
// last command sent.
TEST(ControlLoopShutdown, SendFinalZeroIsIdempotent) {
  ScriptedJoystick joystick;
  joystick.connect(true);
  RecordingSink sink;
  auto loop = std::make_unique<ControlLoop>(ControlLoopConfig{}, joystick, sink);
  loop->set_link_up(true);
  loop->set_autonomous(autonomous_arm(0.05, Clock::now()));
  loop->step(Clock::now());
  ASSERT_DOUBLE_EQ(sink.last().arm.vx, 0.05);
  loop->send_final_zero();
  ASSERT_EQ(sink.size(), 2u);
  EXPECT_TRUE(sink.last().arm.is_zero());
  EXPECT_EQ(sink.last().zero_reasons, kZeroShutdown);
  EXPECT_EQ(loop->status().last.zero_reasons, kZeroShutdown);
  loop->send_final_zero();
  loop->stop();
  EXPECT_EQ(sink.size(), 2u);
  loop->step(Clock::now());  // moving again: a final zero is due again
  ASSERT_DOUBLE_EQ(sink.last().arm.vx, 0.05);
  loop->send_final_zero();
  ASSERT_EQ(sink.size(), 4u);
  EXPECT_EQ(sink.last().zero_reasons, kZeroShutdown);
  loop.reset();
  EXPECT_EQ(sink.size(), 4u);
}

// The travel integral counts each SENT command from its tick to the next:
// 0.1 m/s for 10 intervals of 20 ms is 0.02 m; under an e-stop it stops
// growing once the last moving command's interval is counted.
TEST_F(LoopFixture, ArmTravelIntegratesTheTwistsSent) {
  const Clock::time_point t0 = Clock::now() + 1s;
  AutonomousCommand a = autonomous_arm(0.1, t0);
  a.arm.wz = -0.5;
  loop.set_autonomous(a);
  const Twist before = loop.status().arm_travel;
  EXPECT_TRUE(before.is_zero());  // only hold commands were sent so far
  Clock::time_point t = t0;
  const auto step_at = [&](Clock::time_point when) {
    joystick.freeze_stamp(when);  // the joystick is as fresh as the scripted instant
    loop.step(when);
  };
  step_at(t);  // the first moving command: it has not acted yet
  for (int i = 0; i < 10; ++i) step_at(t += 20ms);
  Twist travel = loop.status().arm_travel;
  EXPECT_NEAR(travel.vx, 0.1 * 0.2, 1e-12);
  EXPECT_NEAR(travel.wz, -0.5 * 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(travel.vy, 0.0);

  loop.engage_estop();
  step_at(t += 20ms);  // the command sent at the previous tick acted until now
  EXPECT_NEAR(loop.status().arm_travel.vx, 0.1 * 0.22, 1e-12);
  for (int i = 0; i < 5; ++i) step_at(t += 20ms);
  EXPECT_NEAR(loop.status().arm_travel.vx, 0.1 * 0.22, 1e-12);

  ASSERT_TRUE(loop.reset_estop());
  ASSERT_TRUE(loop.resume());
  step_at(t += 20ms);
  step_at(t += 1s);  // a stalled loop: the interval is clamped to 0.1 s
  EXPECT_NEAR(loop.status().arm_travel.vx, 0.1 * 0.32, 1e-12);
}
