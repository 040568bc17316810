// What the joystick service publishes: the newest state and the button
// events. Shared by the service (joystick.hpp), safety and the control loop.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "teleop/command.hpp"

namespace vap::teleop {

enum class Button { kTrigger, kModeCycle, kGripperToggle, kEstop, kDeadman };

// One press or release of a mapped button; stamp = when the service saw it.
struct ButtonEvent {
  Button button = Button::kTrigger;
  bool pressed = false;
  Clock::time_point stamp{};
};

struct JoystickState {
  bool connected = false;
  std::string device_name;       // SDL's name of the open device; empty while disconnected
  std::uint64_t connection = 0;  // increments at every (re)connection; 0 = never connected
  // Shaped by shape_axis into [-1, 1]: +x stick right, +y stick pushed forward
  // (away from the operator: SDL's negative raw y, so the default mapping
  // inverts y), +twist clockwise seen from above. All 0 while disconnected.
  double x = 0.0, y = 0.0, twist = 0.0;
  // Held now (all false while disconnected; deadman false when not mapped).
  bool trigger = false, mode_cycle = false, gripper_toggle = false, estop = false, deadman = false;
  // false only for the keyboard device (keyboard_input.hpp) while the station
  // window does not have focus: safety then zeroes motion like a released
  // dead-man (kZeroNoFocus), without latching. A joystick is always "focused".
  bool focused = true;
  // Refreshed by the service thread at every loop iteration while it runs
  // (about every 10 ms, even with no events), so a stale stamp means the
  // service stopped, not an idle stick.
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
