// Safety: pure logic applied to every command,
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
//    older than its limit, when the robot link is down, and, for the keyboard
//    device, while the station window does not have focus (kZeroNoFocus: for
//    manual commands, and for autonomous ones while the operator's device is
//    required for autonomy).
//  - Centre rule: after a joystick (re)connection (a switch between devices
//    counts as one) manual motion waits until the stick has been seen back at
//    centre (a stick held over when the device came back must not move the
//    robot).
//  - Re-arm after a stop: when a stop cause ENDS - the e-stop is reset, the
//    robot link comes back after it had been up once, or a lost joystick is
//    connected again - all motion, manual and autonomous, waits until the
//    stick has been seen centred (when a stick is connected), and autonomous
//    motion also waits until resume() (kZeroAwaitingResume): a reset or a
//    returning link never restarts a held stick or a running goal by itself.
//    A lost joystick's return needs resume() only while the joystick is
//    required for autonomy (otherwise its loss never stopped autonomy). The
//    first link-up needs no resume. Freshness checks (stale joystick or vision,
//    dead-man, no focus, invalid values) are transient and do not re-arm.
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
  double v_lim_mps = 0.40;   // thesis §4.1.16
  double w_lim_radps = 1.0;  // rotation limit (the thesis gives none)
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
  // Releases a latched e-stop and re-arms (centre rule and resume, above);
  // refused (returns false) while the e-stop button is held. true when the
  // e-stop was not latched.
  bool reset_estop(const JoystickState& joystick);
  bool estopped() const { return estop_; }

  // The operator lets autonomous motion go again after a stop. Refused
  // (false) while the e-stop is latched; true otherwise (also when nothing
  // waited). The centre rule still applies after it.
  bool resume();
  bool awaiting_resume() const { return awaiting_resume_; }

  // The command as it may leave: clamped, or zero motion with the reasons.
  MotionCommand apply(MotionCommand command, const SafetyInputs& inputs);

  const SafetyConfig& config() const { return config_; }

 private:
  void observe(const SafetyInputs& inputs);
  void rearm(bool needs_resume);
  bool centred(const JoystickState& js) const;
  std::uint32_t reasons_for(const MotionCommand& command, const SafetyInputs& inputs) const;

  SafetyConfig config_;
  bool estop_ = false;
  bool awaiting_resume_ = false;
  bool centre_after_stop_ = false;        // a stop cause ended; stick not yet seen centred since
  std::uint64_t centred_connection_ = 0;  // last connection seen back at centre
  bool link_was_up_ = false;              // at the previous apply
  bool link_ever_up_ = false;
  bool stick_was_connected_ = false;  // at the previous apply
  bool stick_lost_ = false;           // a connected stick was seen disconnected, not yet back
};

// Scales (vx, vy, vz) to norm <= v_max and (wx, wy, wz) to norm <= w_max.
Twist clamp_twist(const Twist& t, double v_max, double w_max);

// The names of the ZeroReason flags set in `reasons`, comma-separated in bit
// order ("estop", "deadman", "joystick_lost", "joystick_stale",
// "vision_stale", "link_down", "awaiting_centre", "invalid",
// "awaiting_resume", "shutdown", "no_focus"; unknown bits as "0x.."); "" for
// none. For logs and session files.
std::string zero_reason_names(std::uint32_t reasons);

// What the operator reads on the HUD: words for each reason in `reasons`,
// the most important first (what the operator must do, or what is wrong,
// before anything can move), joined by "; ", e.g. "E-STOP engaged: Ctrl+R
// resets; Robot link down". Unknown bits are left out; "" when nothing
// zeroes motion.
std::string zero_reason_text(std::uint32_t reasons);

}  // namespace vap::teleop
