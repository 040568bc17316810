// Control modes of thesis §4.1.18 and the manual commands: which axes the
// joystick moves, how the mode button
// cycles through the modes the current subtask allows, and stick deflection to
// a velocity in the active mode's axes.
//
// Thesis §4.1.18 names three manual axis sets (XY in the image plane, Z, roll
// theta_z) plus a "non-acting state in which the arm will be held"; the issue
// adds base XY, base rotation and end-effector pitch, and the yaw-selection
// gesture of fig. 2.7 (the twist turns a proposed gripper angle, the trigger
// confirms it) as a mode of its own.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "teleop/command.hpp"

namespace vap::teleop {

enum class ControlMode {
  kHold,          // no motion
  kArmXY,         // stick x, y: end effector in the image plane
  kArmZ,          // stick y: towards / away from the table
  kArmRoll,       // twist (theta_z): roll about the optical axis
  kArmPitch,      // stick y: end-effector pitch
  kBaseXY,        // stick x, y: base forward / sideways
  kBaseRotation,  // twist: base yaw
  kYawSelect,     // twist turns the proposed gripper angle; no motion
};

// Short upper-case label for the HUD's control-mode indicator, e.g. "ARM XY".
const char* mode_label(ControlMode mode);
// Lower-case snake_case name used in configuration files, e.g. "arm_xy".
const char* mode_name(ControlMode mode);
// The mode of a snake_case name; throws std::invalid_argument naming it.
ControlMode mode_from_name(const std::string& name);

// Full-deflection speeds of the manual modes. SI units. Safety still clamps
// every command to its limits (safety.hpp) whatever these say.
struct ManualSpeeds {
  double arm_xy_mps = 0.10;
  double arm_z_mps = 0.05;
  double arm_roll_radps = 0.60;
  double arm_pitch_radps = 0.30;
  double base_xy_mps = 0.30;
  double base_rotation_radps = 0.50;
  double yaw_select_radps = 1.50;  // how fast the twist turns the proposed gripper angle

  // Each must be finite and > 0; throws std::invalid_argument naming the key.
  void validate() const;
};

// The axes of the joystick the manual commands read (shaped, [-1, 1]).
struct StickAxes {
  double x = 0.0;      // right
  double y = 0.0;      // pushed forward
  double twist = 0.0;  // clockwise seen from above
};

// Stick deflection to a velocity in the mode's axes; every other component 0.
//  - arm XY: +x right -> +vx (image right); forward -> -vy (image up).
//  - arm Z: forward -> -vz (up, away from the table).
//  - arm roll: clockwise twist -> +wz (clockwise on screen, command.hpp).
//  - arm pitch: forward -> +wy.
//  - base XY: forward -> +vx, right -> -vy (REP 103: +y is left).
//  - base rotation: clockwise twist -> -wz (REP 103 yaw is counter-clockwise).
//  - hold, yaw select: zero.
// Speeds scale linearly with deflection (shaping is the axis function's job).
struct ManualMotion {
  Twist arm;
  Twist base;
};
ManualMotion manual_motion(ControlMode mode, const StickAxes& axes, const ManualSpeeds& speeds);

// The mode button's cycle over the modes the current subtask allows.
class ModeCycler {
 public:
  // Starts on hold with only hold allowed.
  ModeCycler();
  // The modes the current subtask allows, in cycle order; hold is appended
  // when missing (thesis: the cycle includes the non-acting state). The active
  // mode is kept if still allowed, otherwise it becomes the first listed.
  void set_allowed(std::vector<ControlMode> modes);
  const std::vector<ControlMode>& allowed() const { return allowed_; }
  // Advances to the next allowed mode (wrapping); returns it.
  ControlMode cycle();
  ControlMode active() const { return allowed_[index_]; }

 private:
  std::vector<ControlMode> allowed_;
  std::size_t index_ = 0;
};

// Yaw selection (thesis fig. 2.7 right): the twist turns a proposed gripper
// closing angle on screen; the trigger confirms it. Angles in radians in
// [0, pi), the grasp-angle convention of the vision library (the line the
// fingers close along, from the image +x axis, counter-clockwise on screen).
class YawSelection {
 public:
  // Starts a proposal at `initial_rad` (wrapped into [0, pi)).
  void begin(double initial_rad);
  // Turns the proposal by twist * rate * dt: clockwise twist turns the line
  // clockwise on screen (decreasing angle). Ignored when not active.
  void update(double twist, double rate_radps, double dt_s);
  // Ends the gesture and returns the confirmed angle; nullopt when no gesture
  // was active.
  std::optional<double> confirm();
  bool active() const { return active_; }
  double proposal_rad() const { return angle_; }

 private:
  bool active_ = false;
  double angle_ = 0.0;
};

}  // namespace vap::teleop
