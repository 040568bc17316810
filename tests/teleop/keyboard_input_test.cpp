// The keyboard device and the fallback input, through the real control loop
// with a recording sink: held keys drive the manual modes in the screen
// directions the HUD shows, button keys give press and release events, focus
// loss releases every key and zeroes motion without latching, and the
// fallback switches between the joystick and the keyboard as a reconnection.
#include "teleop/keyboard_input.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "loop_doubles.hpp"
#include "teleop/control_loop.hpp"

using namespace vap::teleop;
using namespace std::chrono_literals;
using Key = KeyboardInput::Key;
using test_support::RecordingSink;
using test_support::ScriptedJoystick;

namespace {

AutonomousCommand autonomous_arm(double vx) {
  AutonomousCommand a;
  a.arm.vx = vx;
  a.vision_stamp = Clock::now();
  a.vision_max_age_s = 60.0;
  return a;
}

struct KeyboardLoop : ::testing::Test {
  KeyboardInput keyboard;
  RecordingSink sink;
  ControlLoop loop{ControlLoopConfig{}, keyboard, sink};
  void SetUp() override {
    keyboard.set_focused(true);
    loop.set_link_up(true);
    tick();
  }
  MotionCommand tick() {
    loop.step(Clock::now());
    return sink.last();
  }
  // Presses and releases a key, as one key stroke.
  void stroke(Key key) {
    keyboard.set_key(key, true);
    keyboard.set_key(key, false);
  }
  // Makes `mode` the only one allowed besides hold, and active (with the mode
  // key when hold is still active).
  void enter(ControlMode mode) {
    loop.set_allowed_modes({mode});
    if (loop.status().mode != mode) stroke(Key::kModeCycle);
    tick();
    ASSERT_EQ(loop.status().mode, mode);
  }
};

}  // namespace

TEST(KeyForLetter, MapsTheDocumentedLettersInEitherCase) {
  const std::vector<std::pair<char, Key>> expected = {
      {'i', Key::kUp},        {'k', Key::kDown},       {'j', Key::kLeft},          {'l', Key::kRight},
      {'u', Key::kTwistLeft}, {'o', Key::kTwistRight}, {'m', Key::kModeCycle},     {'g', Key::kGripperToggle},
      {'t', Key::kTrigger},   {'I', Key::kUp},         {'G', Key::kGripperToggle},
  };
  for (const auto& [letter, key] : expected) {
    ASSERT_TRUE(key_for_letter(letter).has_value()) << letter;
    EXPECT_EQ(*key_for_letter(letter), key) << letter;
  }
  for (const char other : {' ', 'r', 'R', 'x', '\n', '1'}) EXPECT_FALSE(key_for_letter(other).has_value()) << other;
}

// I moves the arm image-up (-vy), L image-right (+vx), K and J the opposite;
// O turns it clockwise on screen (+wz), U counter-clockwise.
TEST_F(KeyboardLoop, HeldKeysDriveTheArmInScreenDirections) {
  const ManualSpeeds speeds;
  enter(ControlMode::kArmXY);
  keyboard.set_key(Key::kUp, true);
  EXPECT_DOUBLE_EQ(tick().arm.vy, -speeds.arm_xy_mps);
  keyboard.set_key(Key::kUp, false);
  keyboard.set_key(Key::kDown, true);
  EXPECT_DOUBLE_EQ(tick().arm.vy, speeds.arm_xy_mps);
  keyboard.set_key(Key::kDown, false);
  keyboard.set_key(Key::kRight, true);
  MotionCommand c = tick();
  EXPECT_DOUBLE_EQ(c.arm.vx, speeds.arm_xy_mps);
  EXPECT_DOUBLE_EQ(c.arm.vy, 0.0);
  keyboard.set_key(Key::kLeft, true);  // opposite keys cancel
  EXPECT_TRUE(tick().arm.is_zero());
  keyboard.set_key(Key::kRight, false);
  EXPECT_DOUBLE_EQ(tick().arm.vx, -speeds.arm_xy_mps);
  keyboard.set_key(Key::kLeft, false);
  EXPECT_TRUE(tick().arm.is_zero());  // released: the motion stops

  enter(ControlMode::kArmRoll);
  keyboard.set_key(Key::kTwistRight, true);
  EXPECT_DOUBLE_EQ(tick().arm.wz, speeds.arm_roll_radps);
  keyboard.set_key(Key::kTwistRight, false);
  keyboard.set_key(Key::kTwistLeft, true);
  EXPECT_DOUBLE_EQ(tick().arm.wz, -speeds.arm_roll_radps);
}

TEST_F(KeyboardLoop, ButtonKeysCycleTheModeToggleTheGripperAndConfirm) {
  loop.set_allowed_modes({ControlMode::kArmXY, ControlMode::kArmZ});
  loop.take_events();
  stroke(Key::kModeCycle);
  stroke(Key::kGripperToggle);
  stroke(Key::kTrigger);
  const MotionCommand c = tick();
  EXPECT_EQ(loop.status().mode, ControlMode::kArmXY);
  EXPECT_EQ(c.gripper, Gripper::kClosed);
  const std::vector<ControlEvent> e = loop.take_events();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[0].kind, ControlEvent::Kind::kModeChanged);
  EXPECT_EQ(e[1].kind, ControlEvent::Kind::kGripperToggled);
  EXPECT_EQ(e[2].kind, ControlEvent::Kind::kConfirm);
}

TEST(KeyboardInput, ButtonKeysGiveOnePressAndOneReleaseDespiteAutoRepeat) {
  KeyboardInput keyboard;
  keyboard.set_focused(true);
  keyboard.set_key(Key::kGripperToggle, true);
  keyboard.set_key(Key::kGripperToggle, true);  // auto-repeat
  EXPECT_TRUE(keyboard.state().gripper_toggle);
  keyboard.set_key(Key::kGripperToggle, false);
  keyboard.set_key(Key::kUp, true);  // a direction key is an axis, not an event
  const std::vector<ButtonEvent> events = keyboard.take_events();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].button, Button::kGripperToggle);
  EXPECT_TRUE(events[0].pressed);
  EXPECT_EQ(events[1].button, Button::kGripperToggle);
  EXPECT_FALSE(events[1].pressed);
  const JoystickState s = keyboard.state();
  EXPECT_TRUE(s.connected);
  EXPECT_EQ(s.device_name, "keyboard");
  EXPECT_DOUBLE_EQ(s.y, 1.0);
  EXPECT_FALSE(s.gripper_toggle);
}

// Keys held while focus leaves are released at once (and their buttons
// report a release); presses without focus are ignored.
TEST(KeyboardInput, FocusLossReleasesEveryKey) {
  KeyboardInput keyboard;
  EXPECT_FALSE(keyboard.state().focused);  // until the window says it has focus
  keyboard.set_key(Key::kRight, true);
  EXPECT_DOUBLE_EQ(keyboard.state().x, 0.0);
  keyboard.set_focused(true);
  keyboard.set_key(Key::kRight, true);
  keyboard.set_key(Key::kTrigger, true);
  keyboard.take_events();
  keyboard.set_focused(false);
  const JoystickState s = keyboard.state();
  EXPECT_FALSE(s.focused);
  EXPECT_DOUBLE_EQ(s.x, 0.0);
  EXPECT_FALSE(s.trigger);
  const std::vector<ButtonEvent> events = keyboard.take_events();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].button, Button::kTrigger);
  EXPECT_FALSE(events[0].pressed);
  keyboard.set_focused(true);
  EXPECT_DOUBLE_EQ(keyboard.state().x, 0.0);  // still released after focus returns
}

// Without focus, manual and autonomous motion are zero (kZeroNoFocus); focus
// back, both move again with no resume (not a latching stop).
TEST_F(KeyboardLoop, NoFocusZeroesManualAndAutonomousWithoutLatching) {
  enter(ControlMode::kArmXY);
  keyboard.set_key(Key::kRight, true);
  ASSERT_FALSE(tick().arm.is_zero());
  keyboard.set_focused(false);
  MotionCommand c = tick();
  EXPECT_TRUE(c.arm.is_zero());
  EXPECT_EQ(c.zero_reasons, kZeroNoFocus);
  keyboard.set_key(Key::kRight, true);  // no focus: ignored
  EXPECT_EQ(tick().zero_reasons, kZeroNoFocus);

  loop.set_autonomous(autonomous_arm(0.05));
  c = tick();
  EXPECT_TRUE(c.arm.is_zero());
  EXPECT_EQ(c.zero_reasons, kZeroNoFocus);
  keyboard.set_focused(true);
  EXPECT_DOUBLE_EQ(tick().arm.vx, 0.05);
  EXPECT_FALSE(loop.status().awaiting_resume);
  loop.set_autonomous(std::nullopt);
  keyboard.set_key(Key::kRight, true);
  EXPECT_DOUBLE_EQ(tick().arm.vx, ManualSpeeds{}.arm_xy_mps);
}

// Primary while connected, else the fallback; only the device in use gives
// events; a switch is a new connection.
TEST(FallbackInput, UsesThePrimaryWhileItIsConnected) {
  ScriptedJoystick stick;
  KeyboardInput keyboard;
  keyboard.set_focused(true);
  FallbackInput input(stick, keyboard);

  JoystickState s = input.state();
  EXPECT_EQ(s.device_name, "keyboard");
  const std::uint64_t first = s.connection;
  EXPECT_EQ(input.state().connection, first);  // no switch, no new connection
  stick.press(Button::kTrigger);
  keyboard.set_key(Key::kGripperToggle, true);
  std::vector<ButtonEvent> events = input.take_events();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].button, Button::kGripperToggle);

  stick.connect(true);
  stick.set(0.5, 0.0, 0.0);
  s = input.state();
  EXPECT_DOUBLE_EQ(s.x, 0.5);
  EXPECT_TRUE(s.focused);
  EXPECT_GT(s.connection, first);
  const std::uint64_t second = s.connection;
  stick.press(Button::kTrigger);
  keyboard.set_key(Key::kGripperToggle, false);
  events = input.take_events();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].button, Button::kTrigger);

  stick.connect(false);
  stick.connect(true);  // the stick came back: a reconnection of the device in use
  EXPECT_GT(input.state().connection, second);
}

// Through the loop: a key held when the joystick is unplugged moves nothing
// until released (the centre rule), but a running autonomous module goes on:
// the switch is not a loss.
TEST(FallbackInput, ASwitchIsAReconnectionForTheCentreRule) {
  ScriptedJoystick stick;
  stick.connect(true);
  KeyboardInput keyboard;
  keyboard.set_focused(true);
  FallbackInput input(stick, keyboard);
  RecordingSink sink;
  ControlLoop loop(ControlLoopConfig{}, input, sink);
  loop.set_link_up(true);
  loop.set_allowed_modes({ControlMode::kArmXY});
  stick.press(Button::kModeCycle);
  loop.step(Clock::now());
  ASSERT_EQ(loop.status().mode, ControlMode::kArmXY);

  keyboard.set_key(Key::kRight, true);
  stick.connect(false);
  for (int i = 0; i < 3; ++i) {
    loop.step(Clock::now());
    EXPECT_EQ(sink.last().zero_reasons, kZeroAwaitingCentre) << "tick " << i;
  }
  keyboard.set_key(Key::kRight, false);
  loop.step(Clock::now());
  EXPECT_EQ(sink.last().zero_reasons, kZeroNone);
  keyboard.set_key(Key::kRight, true);
  loop.step(Clock::now());
  EXPECT_DOUBLE_EQ(sink.last().arm.vx, ManualSpeeds{}.arm_xy_mps);

  keyboard.set_key(Key::kRight, false);
  loop.set_autonomous(autonomous_arm(0.05));
  loop.step(Clock::now());
  ASSERT_DOUBLE_EQ(sink.last().arm.vx, 0.05);
  stick.connect(true);  // back to the joystick mid-module
  loop.step(Clock::now());
  EXPECT_DOUBLE_EQ(sink.last().arm.vx, 0.05);
  EXPECT_FALSE(loop.status().awaiting_resume);
}
