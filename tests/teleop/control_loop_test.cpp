// Control-loop logic with a scripted joystick (a unit-test double of the
// JoystickInput interface); the SDL-driven tests are in joystick_loop_test.cpp.
#include "teleop/control_loop.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

using namespace vap::teleop;
using namespace std::chrono_literals;

namespace {

class ScriptedJoystick : public JoystickInput {
 public:
  JoystickState state() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    JoystickState s = state_;
    s.stamp = stamp_override_ ? *stamp_override_ : Clock::now();
    return s;
  }
  std::vector<ButtonEvent> take_events() override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(events_, {});
  }
  void press(Button b) {
    const std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back({b, true, Clock::now()});
    events_.push_back({b, false, Clock::now()});
  }
  void set(double x, double y, double twist) {
    const std::lock_guard<std::mutex> lock(mutex_);
    state_.x = x;
    state_.y = y;
    state_.twist = twist;
  }
  void connect(bool on) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (on && !state_.connected) ++state_.connection;
    state_.connected = on;
  }
  void freeze_stamp(Clock::time_point t) {
    const std::lock_guard<std::mutex> lock(mutex_);
    stamp_override_ = t;
  }

 private:
  mutable std::mutex mutex_;
  JoystickState state_;
  std::vector<ButtonEvent> events_;
  std::optional<Clock::time_point> stamp_override_;
};

class RecordingSink : public CommandSink {
 public:
  void send(const MotionCommand& c) override {
    const std::lock_guard<std::mutex> lock(mutex_);
    commands_.push_back(c);
  }
  std::vector<MotionCommand> commands() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }
  MotionCommand last() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return commands_.back();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<MotionCommand> commands_;
};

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
  EXPECT_FALSE(tick().arm.is_zero());
}

TEST_F(LoopFixture, YawSelectionTurnsWithTheTwistAndTheTriggerConfirmsIt) {
  loop.set_allowed_modes({ControlMode::kYawSelect});
  joystick.press(Button::kModeCycle);
  tick();
  ASSERT_EQ(loop.status().mode, ControlMode::kYawSelect);
  loop.begin_yaw_selection(1.0);
  joystick.set(0.0, 0.0, 1.0);
  Clock::time_point t = Clock::now();
  for (int i = 0; i < 10; ++i) {
    t += 20ms;
    loop.step(t);
    EXPECT_TRUE(sink.last().arm.is_zero());  // the gesture moves nothing
  }
  const double rate = ManualSpeeds{}.yaw_select_radps;
  ASSERT_TRUE(loop.status().yaw_proposal_rad.has_value());
  // Ten 20 ms intervals (the first one from the mode-cycle tick, a few µs off).
  const double expected = 1.0 - 10 * 0.020 * rate;
  EXPECT_NEAR(*loop.status().yaw_proposal_rad, expected, 1e-3);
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
  EXPECT_EQ(stats.ticks, sent);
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
