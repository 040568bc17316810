// What the joystick service publishes: the newest state and the button
// events. Shared by the service (joystick.hpp), safety and the control loop.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "teleop/command.hpp"

namespace vap::teleop {

enum class Button { kTrigger, kModeCycle, kGripperToggle, kEstop, kDeadman };

struct ButtonEvent {
  Button button = Button::kTrigger;
  bool pressed = false;
  Clock::time_point stamp{};
};

struct JoystickState {
  bool connected = false;
  std::string device_name;
  std::uint64_t connection = 0;  // increments at every (re)connection; 0 = never connected
  // Shaped axes in [-1, 1]: +x stick right, +y stick pushed forward (away from
  // the operator), +twist clockwise seen from above.
  double x = 0.0, y = 0.0, twist = 0.0;
  bool trigger = false, mode_cycle = false, gripper_toggle = false, estop = false, deadman = false;  // held now
  // Refreshed by the service thread at every iteration while it runs (even
  // without events): a stale stamp means the service stopped, not an idle stick.
  Clock::time_point stamp{};
};

// Where the control loop reads the joystick from (JoystickService, or a
// scripted source in unit tests).
class JoystickInput {
 public:
  virtual ~JoystickInput() = default;
  virtual JoystickState state() const = 0;
  // Every press and release since the last call, in order.
  virtual std::vector<ButtonEvent> take_events() = 0;
};

}  // namespace vap::teleop
