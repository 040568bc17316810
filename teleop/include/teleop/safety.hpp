// Safety (issue 4, deliverable 5): pure logic applied to every command,
// whatever its source, just before it leaves the control loop.
//
//  - Limits: the translational speed of the arm and of the base (the norm of
//    (vx, vy, vz), so a diagonal is not faster than an axis) is scaled down to
//    v_lim_mps (V_LIM, 0.40 m/s, thesis §4.1.16: below a 1 J injury threshold),
//    the rotational speed (norm of (wx, wy, wz)) to w_lim_radps. Scaling keeps
//    the direction of motion.
//  - E-stop: engage() latches; only reset() releases it, and reset() is
//    refused while the e-stop button is still held.
//  - Dead-man (optional): when required, motion needs the dead-man button held.
//  - Watchdogs: zero motion when the joystick is lost or its state is older
//    than joystick_max_age_s, when an autonomous command's vision input is
//    older than its limit, when the robot link is down, and after a joystick
//    (re)connection until the stick has been seen back at centre (a stick held
//    over when the device came back must not move the robot).
//  - A command with a non-finite value becomes zero.
// Zeroing keeps the gripper state (an e-stop must not drop a held object).
// Every reason that applied is recorded in MotionCommand::zero_reasons.
#pragma once

#include <optional>
#include <string>

#include "teleop/command.hpp"
#include "teleop/joystick_state.hpp"

namespace vap::teleop {

struct SafetyConfig {
  double v_lim_mps = 0.40;      // thesis §4.1.16
  double w_lim_radps = 1.0;     // rotation limit (the thesis gives none)
  double joystick_max_age_s = 0.25;
  bool require_deadman = false;
  // The joystick carries the operator's e-stop: by default an autonomous
  // command is zeroed too when the joystick is lost or stale. false: only
  // manual commands need it (a station stopped from the keyboard).
  bool joystick_required_for_autonomy = true;
  // |axis| at most this counts as centred after a (re)connection.
  double centre_tolerance = 0.05;

  // Throws std::invalid_argument naming the key.
  void validate() const;
};

// What the watchdogs look at, sampled by the control loop at each tick.
struct SafetyInputs {
  Clock::time_point now{};
  JoystickState joystick;
  bool link_up = false;
  // For an autonomous command: when the vision result it was computed from was
  // captured, and how old that may be.
  std::optional<Clock::time_point> vision_stamp;
  double vision_max_age_s = 0.2;
};

class SafetyMonitor {
 public:
  explicit SafetyMonitor(SafetyConfig config = {});

  void engage_estop() { estop_ = true; }
  // Releases a latched e-stop; refused (returns false) while the e-stop
  // button is held.
  bool reset_estop(const JoystickState& joystick);
  bool estopped() const { return estop_; }

  // The command as it may leave: clamped, or zero motion with the reasons.
  MotionCommand apply(MotionCommand command, const SafetyInputs& inputs);

  const SafetyConfig& config() const { return config_; }

 private:
  SafetyConfig config_;
  bool estop_ = false;
  std::uint64_t centred_connection_ = 0;  // last connection seen back at centre
};

// Scales (vx, vy, vz) to norm <= v_max and (wx, wy, wz) to norm <= w_max.
Twist clamp_twist(const Twist& t, double v_max, double w_max);

// The names of the ZeroReason flags set in `reasons`, comma-separated in bit
// order ("estop", "deadman", "joystick_lost", "joystick_stale",
// "vision_stale", "link_down", "awaiting_centre", "invalid"; unknown bits as
// "0x.."); "" for none. For logs and the HUD.
std::string zero_reason_names(std::uint32_t reasons);

}  // namespace vap::teleop
