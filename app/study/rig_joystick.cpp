#include "study/rig_joystick.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "teleop/axis.hpp"

namespace vap::study {

std::int16_t device_reading(double deflection, const teleop::AxisShaping& shaping) {
  // An inverted axis is one whose device reads negative for a positive
  // deflection (the flight stick's y: pushed forward reads negative).
  const double device = std::clamp(shaping.invert ? -deflection : deflection, -1.0, 1.0);
  return static_cast<std::int16_t>(std::lround(device * 32767.0));
}

double shaped_deflection(double deflection, const teleop::AxisShaping& shaping) {
  return teleop::shape_axis(device_reading(deflection, shaping), shaping);
}

namespace {

// A virtual device with every axis and button the mapping names.
teleop::VirtualJoystick operator_device(const teleop::JoystickMapping& m) {
  const int axes = 1 + std::max({m.x.index, m.y.index, m.twist.index});
  const teleop::ButtonMapping& b = m.buttons;
  const int buttons = 1 + std::max({b.trigger, b.mode_cycle, b.gripper_toggle, b.estop, b.deadman.value_or(0)});
  return teleop::VirtualJoystick("VAP simulated operator", 0x1209, 0x0a50, axes, buttons);
}

}  // namespace

OperatorStick::OperatorStick(teleop::JoystickMapping mapping)
    : mapping_((mapping.validate(), std::move(mapping))), device_(operator_device(mapping_)) {}

void OperatorStick::hold(const simop::OperatorAction& a) {
  device_.axis(mapping_.x.index, device_reading(a.x, mapping_.x.shaping));
  device_.axis(mapping_.y.index, device_reading(a.y, mapping_.y.shaping));
  device_.axis(mapping_.twist.index, device_reading(a.twist, mapping_.twist.shaping));
  device_.button(mapping_.buttons.trigger, a.trigger);
  device_.button(mapping_.buttons.mode_cycle, a.mode_cycle);
  device_.button(mapping_.buttons.gripper_toggle, a.gripper_toggle);
}

RigJoystick::RigJoystick(teleop::JoystickMapping mapping) : mapping_(std::move(mapping)) {
  mapping_.validate();
  state_.connected = true;
  state_.device_name = "simulated operator";
  state_.connection = 1;
}

void RigJoystick::press(teleop::Button button, bool held, bool& current, teleop::Clock::time_point now) {
  if (held == current) return;
  current = held;
  events_.push_back(teleop::ButtonEvent{button, held, now});
}

void RigJoystick::hold(const simop::OperatorAction& action, teleop::Clock::time_point now) {
  state_.stamp = now;
  state_.x = shaped_deflection(action.x, mapping_.x.shaping);
  state_.y = shaped_deflection(action.y, mapping_.y.shaping);
  state_.twist = shaped_deflection(action.twist, mapping_.twist.shaping);
  press(teleop::Button::kTrigger, action.trigger, state_.trigger, now);
  press(teleop::Button::kModeCycle, action.mode_cycle, state_.mode_cycle, now);
  press(teleop::Button::kGripperToggle, action.gripper_toggle, state_.gripper_toggle, now);
}

void RigJoystick::release(teleop::Clock::time_point now) { hold(simop::OperatorAction{}, now); }

std::vector<teleop::ButtonEvent> RigJoystick::take_events() { return std::exchange(events_, {}); }

}  // namespace vap::study
