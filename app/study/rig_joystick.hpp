// The simulated operator's hands on the station's input path: a
// teleop::JoystickInput whose state is what the operator holds now, shaped as
// the real joystick service shapes a stick (teleop/mapping.hpp: deadzone,
// inversion, expo, scale of each axis), and whose button events are the edges
// of what it holds, stamped on the rig's simulated clock. The control loop
// reads it as it reads the SDL joystick service, so mode cycling, the trigger's
// confirm, the gripper toggle and safety's joystick checks all run unchanged.
#pragma once

#include <cstdint>
#include <vector>

#include "operator/sim_operator.hpp"
#include "teleop/joystick_state.hpp"
#include "teleop/mapping.hpp"
#include "teleop/virtual_joystick.hpp"

namespace vap::study {

class RigJoystick : public teleop::JoystickInput {
 public:
  explicit RigJoystick(teleop::JoystickMapping mapping = {});

  // What the operator does at `now`: axes as physical deflections in [-1, 1]
  // (+y pushed forward), buttons held. A change of a button is an event.
  void hold(const simop::OperatorAction& action, teleop::Clock::time_point now);
  // The stick let go and every button released (e.g. while the robot resets).
  void release(teleop::Clock::time_point now);

  teleop::JoystickState state() const override { return state_; }
  std::vector<teleop::ButtonEvent> take_events() override;

 private:
  void press(teleop::Button button, bool held, bool& current, teleop::Clock::time_point now);

  teleop::JoystickMapping mapping_;
  teleop::JoystickState state_;
  std::vector<teleop::ButtonEvent> events_;
};

// The simulated operator's hands on a real input path (vap-study's ROS mode):
// an SDL virtual joystick that the station's JoystickService opens as it
// would a USB stick, its axes and buttons set to what the operator holds, at
// the mapping's indices and with the device's sign convention, so the
// service's shaping (deadzone, inversion, expo, scale) gives what
// RigJoystick gives. The caller's thread must hold
// SDL_InitSubSystem(SDL_INIT_JOYSTICK) while it exists (VirtualJoystick).
class OperatorStick {
 public:
  // Throws std::runtime_error when SDL refuses the virtual device.
  explicit OperatorStick(teleop::JoystickMapping mapping = {});

  void hold(const simop::OperatorAction& action);
  void release() { hold(simop::OperatorAction{}); }

 private:
  teleop::JoystickMapping mapping_;
  teleop::VirtualJoystick device_;
};

// The raw SDL reading of a physical deflection in [-1, 1] on an axis shaped
// by `shaping` (the inverse of the device's sign convention: an inverted axis
// reads negative when deflected positively).
std::int16_t device_reading(double deflection, const teleop::AxisShaping& shaping);
// That reading shaped as the service does.
double shaped_deflection(double deflection, const teleop::AxisShaping& shaping);

}  // namespace vap::study
