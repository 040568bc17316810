// The motion command every part of teleop produces and the control loop hands
// to its sink. SI units throughout: metres, seconds, radians.
//
// Frames (thesis §4.1.16, fig. 4.15: the wrist camera's optical axis is the
// gripper's principal axis, so the arm is commanded in the camera frame):
//  - arm: the end effector in the camera frame. +x = image right, +y = image
//    down, +z = along the optical axis, away from the camera (towards the
//    table); roll (wz) about +z, positive turning +x towards +y (clockwise as
//    seen on screen); pitch (wy) about +y.
//  - base: the mobile base's own frame (ROS REP 103): +x forward, +y left,
//    yaw (wz) counter-clockwise seen from above.
#pragma once

#include <chrono>
#include <cstdint>

namespace vap::teleop {

using Clock = std::chrono::steady_clock;

// Seconds between two steady-clock instants (b - a).
inline double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct Twist {
  double vx = 0.0, vy = 0.0, vz = 0.0;  // m/s
  double wx = 0.0, wy = 0.0, wz = 0.0;  // rad/s
  bool is_zero() const { return vx == 0.0 && vy == 0.0 && vz == 0.0 && wx == 0.0 && wy == 0.0 && wz == 0.0; }
};

// `sum` plus the displacement of `t` held for dt_s, per axis (vx -> x metres,
// ..., wz -> radians): how dead reckoning integrates what was sent.
inline Twist add_travel(Twist sum, const Twist& t, double dt_s) {
  sum.vx += t.vx * dt_s;
  sum.vy += t.vy * dt_s;
  sum.vz += t.vz * dt_s;
  sum.wx += t.wx * dt_s;
  sum.wy += t.wy * dt_s;
  sum.wz += t.wz * dt_s;
  return sum;
}

enum class Gripper { kOpen, kClosed };

// Who produced the motion.
enum class CommandSource { kHold, kManual, kAutonomous };

// Why safety replaced a command with zero motion (bit flags; 0 = it passed).
enum ZeroReason : std::uint32_t {
  kZeroNone = 0,
  kZeroEstop = 1u << 0,           // e-stop latched
  kZeroDeadman = 1u << 1,         // dead-man button required and not held
  kZeroJoystickLost = 1u << 2,    // no joystick connected (manual command, or autonomous while it is required)
  kZeroJoystickStale = 1u << 3,   // joystick state too old (same cases)
  kZeroVisionStale = 1u << 4,     // autonomous command, its vision input too old
  kZeroLinkDown = 1u << 5,        // robot link down
  kZeroAwaitingCentre = 1u << 6,  // stick not yet seen back at centre after a (re)connection or a stop
  kZeroInvalid = 1u << 7,         // a non-finite value in the command
  kZeroAwaitingResume = 1u << 8,  // autonomous command after a stop, until the operator resumes
  kZeroShutdown = 1u << 9,        // the final command sent when the control loop stops
  kZeroNoFocus = 1u << 10,        // keyboard device: the station window does not have focus
};

struct MotionCommand {
  Twist arm;
  Twist base;
  Gripper gripper = Gripper::kOpen;
  CommandSource source = CommandSource::kHold;
  // Set by the control loop when the command leaves: the instant it was
  // computed and its sequence number (1, 2, ...). A sink must not act on a
  // command whose stamp is older than it tolerates.
  Clock::time_point stamp{};
  std::uint64_t sequence = 0;
  std::uint32_t zero_reasons = kZeroNone;  // ZeroReason flags applied by safety
};

}  // namespace vap::teleop
