// The real joystick service feeding the control loop, driven through SDL's
// virtual joystick: a detach in mid-motion gives a zero command
// within one control tick, and after a re-attach motion resumes only once the
// stick has been back at centre. Ticks are counted (the loop is stepped by the
// test), never timed.
#include <SDL.h>
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "loop_doubles.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/joystick.hpp"
#include "virtual_stick.hpp"

using namespace vap::teleop;
using test_support::VirtualStick;
using test_support::wait_until;

namespace {

using test_support::RecordingSink;

struct JoystickLoopTest : ::testing::Test {
  void SetUp() override {
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_JOYSTICK), 0) << SDL_GetError();
    if (SDL_NumJoysticks() != 0) {
      SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
      sdl_ = false;
      GTEST_SKIP() << "a real joystick is attached; this test needs none";
    }
  }
  void TearDown() override {
    if (sdl_) SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  }
  bool sdl_ = true;
};

}  // namespace

TEST_F(JoystickLoopTest, DetachInMidMotionZeroesWithinOneTickAndReattachWaitsForCentre) {
  const JoystickMapping mapping;
  auto stick = std::make_unique<VirtualStick>("VAP Loop Stick", 0x1234, 0x0003);
  JoystickService service(mapping);
  RecordingSink sink;
  ControlLoop loop(ControlLoopConfig{}, service, sink);
  loop.set_link_up(true);
  loop.set_allowed_modes({ControlMode::kArmXY});
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  loop.step(Clock::now());  // the stick is seen at centre

  // Into arm XY with the mode button, then full right.
  stick->button(mapping.buttons.mode_cycle, true);
  ASSERT_TRUE(wait_until([&] { return service.state().mode_cycle; }));
  stick->button(mapping.buttons.mode_cycle, false);
  ASSERT_TRUE(wait_until([&] { return !service.state().mode_cycle; }));
  loop.step(Clock::now());
  ASSERT_EQ(loop.status().mode, ControlMode::kArmXY);
  stick->axis(mapping.x.index, 32767);
  ASSERT_TRUE(wait_until([&] { return service.state().x == 1.0; }));
  loop.step(Clock::now());
  ASSERT_GT(sink.last().arm.vx, 0.0);  // moving

  // Detach in mid-motion: the next tick after the service saw it is zero.
  stick.reset();
  ASSERT_TRUE(wait_until([&] { return !service.state().connected; }));
  loop.step(Clock::now());
  const MotionCommand stopped = sink.last();
  EXPECT_TRUE(stopped.arm.is_zero());
  EXPECT_TRUE(stopped.zero_reasons & kZeroJoystickLost);

  // Re-attach with the stick held over: no motion until it has been centred.
  stick = std::make_unique<VirtualStick>("VAP Loop Stick", 0x1234, 0x0003);
  stick->axis(mapping.x.index, 32767);
  ASSERT_TRUE(wait_until([&] { return service.state().connected && service.state().x == 1.0; }));
  EXPECT_EQ(service.state().connection, 2u);
  for (int tick = 0; tick < 5; ++tick) {
    loop.step(Clock::now());
    EXPECT_TRUE(sink.last().arm.is_zero()) << "tick " << tick;
    EXPECT_TRUE(sink.last().zero_reasons & kZeroAwaitingCentre);
  }
  stick->axis(mapping.x.index, 0);
  ASSERT_TRUE(wait_until([&] { return service.state().x == 0.0; }));
  loop.step(Clock::now());
  EXPECT_EQ(sink.last().zero_reasons, kZeroNone);
  stick->axis(mapping.x.index, 32767);
  ASSERT_TRUE(wait_until([&] { return service.state().x == 1.0; }));
  loop.step(Clock::now());
  EXPECT_GT(sink.last().arm.vx, 0.0);  // resumed
}

// The e-stop button latches through the real service; releasing the button
// does not release the e-stop, an explicit reset does.
TEST_F(JoystickLoopTest, EstopButtonLatchesUntilReset) {
  const JoystickMapping mapping;
  VirtualStick stick("VAP Loop Stick", 0x1234, 0x0004);
  JoystickService service(mapping);
  RecordingSink sink;
  ControlLoop loop(ControlLoopConfig{}, service, sink);
  loop.set_link_up(true);
  loop.set_allowed_modes({ControlMode::kArmXY});
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  loop.step(Clock::now());
  stick.button(mapping.buttons.estop, true);
  ASSERT_TRUE(wait_until([&] { return service.state().estop; }));
  loop.step(Clock::now());
  EXPECT_FALSE(loop.reset_estop());  // still held
  stick.button(mapping.buttons.estop, false);
  ASSERT_TRUE(wait_until([&] { return !service.state().estop; }));
  for (int tick = 0; tick < 3; ++tick) {
    loop.step(Clock::now());
    EXPECT_TRUE(sink.last().zero_reasons & kZeroEstop);
  }
  EXPECT_TRUE(loop.reset_estop());
  loop.step(Clock::now());
  EXPECT_FALSE(sink.last().zero_reasons & kZeroEstop);
}
