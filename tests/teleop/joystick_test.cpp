// JoystickService against SDL's real virtual joysticks: the test thread
// attaches, drives and detaches devices while the service thread pumps SDL.
// The test thread never pumps SDL events itself (that would steal them).
#include "teleop/joystick.hpp"

#include <SDL.h>
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "teleop/axis.hpp"
#include "virtual_stick.hpp"

namespace vap::teleop {

using test_support::VirtualStick;
using test_support::wait_until;

namespace {

struct JoystickServiceTest : ::testing::Test {
  void SetUp() override {
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_JOYSTICK), 0) << SDL_GetError();
    if (SDL_NumJoysticks() != 0) {  // device indices and selectors below assume only the virtual devices
      SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
      sdl_ = false;
      GTEST_SKIP() << "a real joystick is attached; these tests need none";
    }
  }
  void TearDown() override {
    if (sdl_) SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  }
  bool sdl_ = true;

  static JoystickMapping mapping() { return JoystickMapping{}; }
};

TEST_F(JoystickServiceTest, NoDeviceAtStartIsDisconnectedThenAttachConnects) {
  JoystickService service(mapping());
  JoystickState s = service.state();
  EXPECT_FALSE(s.connected);
  EXPECT_EQ(s.connection, 0u);
  EXPECT_EQ(s.x, 0.0);
  // The stamp moves without any event: the thread is alive.
  const Clock::time_point first = s.stamp;
  EXPECT_TRUE(wait_until([&] { return service.state().stamp > first; }));

  VirtualStick stick("VAP Test Stick", 0x1234, 0x0001);
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  s = service.state();
  EXPECT_EQ(s.connection, 1u);
  EXPECT_EQ(s.device_name, "VAP Test Stick");
}

TEST_F(JoystickServiceTest, AxesAndButtonsMapAsConfigured) {
  VirtualStick stick("VAP Test Stick", 0x1234, 0x0001, 4, 8);
  JoystickMapping m;
  m.x = {2, AxisShaping{0.1, 1.0, false, 0.0}};
  m.y = {0, AxisShaping{0.1, 1.0, true, 0.0}};
  m.twist = {3, AxisShaping{0.2, 0.5, false, 0.5}};
  m.buttons = {4, 5, 6, 7, 1};
  JoystickService service(m);
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));

  stick.axis(2, 20000);   // x right
  stick.axis(0, -32768);  // pushed fully forward: SDL reads negative, inverted to +1
  stick.axis(3, -25000);  // twist
  const double want_x = shape_axis(20000, m.x.shaping);
  const double want_twist = shape_axis(-25000, m.twist.shaping);
  ASSERT_TRUE(wait_until([&] {
    const JoystickState s = service.state();
    return s.x == want_x && s.y == 1.0 && s.twist == want_twist;
  })) << "x "
      << service.state().x << " y " << service.state().y << " twist " << service.state().twist;
  EXPECT_GT(want_x, 0.0);
  EXPECT_LT(want_twist, 0.0);
  EXPECT_GE(want_twist, -0.5);

  stick.axis(2, 3000);   // inside x's deadzone: exactly 0
  stick.axis(1, 32767);  // not a mapped axis: nothing changes
  ASSERT_TRUE(wait_until([&] { return service.state().x == 0.0; }));
  EXPECT_EQ(service.state().y, 1.0);

  struct Press {
    int device_button;
    Button role;
    bool JoystickState::*held;
  };
  const std::vector<Press> presses = {{4, Button::kTrigger, &JoystickState::trigger},
                                      {5, Button::kModeCycle, &JoystickState::mode_cycle},
                                      {6, Button::kGripperToggle, &JoystickState::gripper_toggle},
                                      {7, Button::kEstop, &JoystickState::estop},
                                      {1, Button::kDeadman, &JoystickState::deadman}};
  for (const Press& p : presses) {
    stick.button(p.device_button, true);
    ASSERT_TRUE(wait_until([&] { return service.state().*p.held; })) << "button " << p.device_button;
    const std::vector<ButtonEvent> events = service.take_events();
    ASSERT_EQ(events.size(), 1u) << "button " << p.device_button;
    EXPECT_EQ(events[0].button, p.role);
    EXPECT_TRUE(events[0].pressed);
  }
  // An unmapped button gives no event and holds nothing.
  stick.button(0, true);
  stick.button(2, true);
  stick.button(7, false);  // and a mapped one after them, to know they have been seen
  ASSERT_TRUE(wait_until([&] { return !service.state().estop; }));
  const std::vector<ButtonEvent> events = service.take_events();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].button, Button::kEstop);
  EXPECT_FALSE(events[0].pressed);
}

TEST_F(JoystickServiceTest, EveryPressBetweenTwoReadsIsDeliveredInOrder) {
  VirtualStick stick("VAP Test Stick", 0x1234, 0x0001);
  JoystickService service(mapping());
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  const int trigger = mapping().buttons.trigger;
  const int estop = mapping().buttons.estop;
  // Each change is held until the service has seen it (a real device reports
  // every transition too; a virtual one only its value at the next update).
  auto set = [&](int button, bool pressed, bool JoystickState::*held) {
    stick.button(button, pressed);
    ASSERT_TRUE(wait_until([&] { return service.state().*held == pressed; }));
  };
  set(trigger, true, &JoystickState::trigger);
  set(trigger, false, &JoystickState::trigger);
  set(trigger, true, &JoystickState::trigger);
  set(trigger, false, &JoystickState::trigger);
  set(estop, true, &JoystickState::estop);
  set(estop, false, &JoystickState::estop);

  const std::vector<ButtonEvent> events = service.take_events();
  ASSERT_EQ(events.size(), 6u);
  const std::vector<std::pair<Button, bool>> want = {{Button::kTrigger, true}, {Button::kTrigger, false},
                                                     {Button::kTrigger, true}, {Button::kTrigger, false},
                                                     {Button::kEstop, true},   {Button::kEstop, false}};
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(events[i].button, want[i].first) << i;
    EXPECT_EQ(events[i].pressed, want[i].second) << i;
    if (i > 0) {
      EXPECT_GE(events[i].stamp, events[i - 1].stamp) << i;
    }
  }
  EXPECT_TRUE(service.take_events().empty());
  EXPECT_EQ(service.dropped_events(), 0u);
}

TEST_F(JoystickServiceTest, TheEventQueueIsBoundedDroppingTheOldestAndCountingThem) {
  VirtualStick stick("VAP Test Stick", 0x1234, 0x0001);
  JoystickService service(mapping(), 3);
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  const int trigger = mapping().buttons.trigger;
  for (int i = 0; i < 6; ++i) {  // press, release, press, release, press, release
    const bool pressed = i % 2 == 0;
    stick.button(trigger, pressed);
    ASSERT_TRUE(wait_until([&] { return service.state().trigger == pressed; }));
  }
  const std::vector<ButtonEvent> events = service.take_events();
  ASSERT_EQ(events.size(), 3u);
  EXPECT_FALSE(events[0].pressed);
  EXPECT_TRUE(events[1].pressed);
  EXPECT_FALSE(events[2].pressed);
  EXPECT_EQ(service.dropped_events(), 3u);
  EXPECT_THROW(JoystickService(mapping(), 0), std::invalid_argument);
}

TEST_F(JoystickServiceTest, DetachInMidMotionDisconnectsWithZeroAxesAndReleasesButtons) {
  auto stick = std::make_unique<VirtualStick>("VAP Test Stick", 0x1234, 0x0001);
  JoystickService service(mapping());
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  stick->axis(0, 32767);
  stick->axis(1, -32768);
  stick->axis(2, 32767);
  stick->button(mapping().buttons.trigger, true);
  stick->button(mapping().buttons.estop, true);
  ASSERT_TRUE(wait_until([&] {
    const JoystickState s = service.state();
    return s.x == 1.0 && s.y == 1.0 && s.twist == 1.0 && s.trigger && s.estop;
  }));
  service.take_events();

  stick->detach();
  ASSERT_TRUE(wait_until([&] { return !service.state().connected; }));
  const JoystickState s = service.state();
  EXPECT_EQ(s.x, 0.0);
  EXPECT_EQ(s.y, 0.0);
  EXPECT_EQ(s.twist, 0.0);
  EXPECT_FALSE(s.trigger || s.mode_cycle || s.gripper_toggle || s.estop || s.deadman);
  EXPECT_EQ(s.connection, 1u);
  EXPECT_TRUE(s.device_name.empty());
  const std::vector<ButtonEvent> events = service.take_events();
  ASSERT_EQ(events.size(), 2u);  // releases in Button order
  EXPECT_EQ(events[0].button, Button::kTrigger);
  EXPECT_FALSE(events[0].pressed);
  EXPECT_EQ(events[1].button, Button::kEstop);
  EXPECT_FALSE(events[1].pressed);

  // Re-attach: connected again, connection counted, axes from the new device.
  stick = std::make_unique<VirtualStick>("VAP Test Stick", 0x1234, 0x0001);
  ASSERT_TRUE(wait_until([&] { return service.state().connected; }));
  EXPECT_EQ(service.state().connection, 2u);
  EXPECT_EQ(service.state().x, 0.0);
  stick->axis(0, -32768);
  EXPECT_TRUE(wait_until([&] { return service.state().x == -1.0; }));
}

TEST_F(JoystickServiceTest, AButtonHeldWhenTheDeviceConnectsIsReportedAsAPress) {
  VirtualStick stick("VAP Test Stick", 0x1234, 0x0001);
  stick.button(mapping().buttons.estop, true);
  JoystickService service(mapping());
  ASSERT_TRUE(wait_until([&] { return service.state().estop; }));
  const std::vector<ButtonEvent> events = service.take_events();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].button, Button::kEstop);
  EXPECT_TRUE(events[0].pressed);
}

// Two devices; each selector must pick the right one, shown by its name and
// by the axis only that device moves.
struct JoystickTwoDevices : JoystickServiceTest {
  void SetUp() override {
    JoystickServiceTest::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    alpha = std::make_unique<VirtualStick>("VAP Alpha Stick", 0x1111, 0x0001);
    bravo = std::make_unique<VirtualStick>("VAP Bravo Stick", 0x2222, 0x0002);
    alpha->axis(0, -32768);
    bravo->axis(0, 32767);
  }
  void TearDown() override {
    alpha.reset();
    bravo.reset();
    JoystickServiceTest::TearDown();
  }
  void expect_picks(const DeviceSelector& selector, const std::string& name, double x) {
    JoystickMapping m;
    m.device = selector;
    JoystickService service(m);
    ASSERT_TRUE(wait_until([&] { return service.state().connected && service.state().x == x; }))
        << "connected " << service.state().connected << " x " << service.state().x;
    EXPECT_EQ(service.state().device_name, name);
  }
  std::unique_ptr<VirtualStick> alpha, bravo;
};

TEST_F(JoystickTwoDevices, SelectorByIndexPicksThatDevice) {
  expect_picks(DeviceByIndex{0}, "VAP Alpha Stick", -1.0);
  expect_picks(DeviceByIndex{1}, "VAP Bravo Stick", 1.0);
}

TEST_F(JoystickTwoDevices, SelectorByNamePicksTheMatchingDeviceCaseInsensitively) {
  expect_picks(DeviceByName{"bravo"}, "VAP Bravo Stick", 1.0);
  expect_picks(DeviceByName{"Alpha Stick"}, "VAP Alpha Stick", -1.0);
}

TEST_F(JoystickTwoDevices, SelectorByGuidPicksThatDevice) {
  ASSERT_NE(alpha->guid(), bravo->guid());
  expect_picks(DeviceByGuid{bravo->guid()}, "VAP Bravo Stick", 1.0);
  std::string upper = alpha->guid();
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  expect_picks(DeviceByGuid{upper}, "VAP Alpha Stick", -1.0);
}

TEST_F(JoystickTwoDevices, ASelectorMatchingNothingStaysDisconnected) {
  JoystickMapping m;
  m.device = DeviceByName{"Charlie"};
  JoystickService service(m);
  const Clock::time_point first = service.state().stamp;
  ASSERT_TRUE(wait_until([&] { return service.state().stamp > first; }));
  EXPECT_FALSE(service.state().connected);
  // A matching device that appears later is opened.
  VirtualStick charlie("VAP Charlie Stick", 0x3333, 0x0003);
  EXPECT_TRUE(wait_until([&] { return service.state().connected; }));
  EXPECT_EQ(service.state().device_name, "VAP Charlie Stick");
}

TEST_F(JoystickServiceTest, OnlyOneServiceAtATimeAndTheMappingIsValidated) {
  {
    JoystickService service(mapping());
    EXPECT_THROW(JoystickService second(mapping()), std::logic_error);
  }
  JoystickMapping bad;
  bad.x.shaping.deadzone = 1.0;
  EXPECT_THROW(JoystickService service(bad), std::invalid_argument);
  JoystickService again(mapping());  // the first one's end freed the slot
  EXPECT_FALSE(again.state().connected);
}

}  // namespace
}  // namespace vap::teleop
