#include "study/rig_joystick.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "teleop/axis.hpp"

namespace vap::study {

double shaped_deflection(double deflection, const teleop::AxisShaping& shaping) {
  // An inverted axis is one whose device reads negative for a positive
  // deflection (the flight stick's y: pushed forward reads negative).
  const double device = std::clamp(shaping.invert ? -deflection : deflection, -1.0, 1.0);
  const auto raw = static_cast<std::int16_t>(std::lround(device * 32767.0));
  return teleop::shape_axis(raw, shaping);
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
