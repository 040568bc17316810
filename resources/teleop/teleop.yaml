# Default teleop configuration of the VAP station. Must equal
# vap::teleop::TeleopConfig{} (tests/teleop/teleop_config_test.cpp checks it):
# the defaults live in the structs; this file shows them and is the template
# for a site's own file. Every key except `format` may be left out (it then
# keeps the default). Format: see teleop/include/teleop/teleop_config.hpp.
# SI units: m, s, rad; degrees are in the comments only.
format: vap-teleop/1

# The control loop (teleop/include/teleop/control_loop.hpp).
control_loop:
  rate_hz: 50.0                 # (0, 1000]
  # Applied to every command, manual or autonomous (safety.hpp).
  safety:
    v_lim_mps: 0.40             # >= 0; translational speed limit, V_LIM (thesis §4.1.16)
    w_lim_radps: 1.0            # >= 0; rotational speed limit (57.3 deg/s)
    joystick_max_age_s: 0.25    # > 0; older joystick state zeroes motion
    require_deadman: false      # true: motion only while the dead-man button is held
    joystick_required_for_autonomy: true   # false: a lost joystick zeroes manual commands only
    centre_tolerance: 0.05      # [0, 1); |axis| at most this counts as centred after a (re)connection
  # Full-deflection speeds of the manual modes (modes.hpp), each > 0.
  manual_speeds:
    arm_xy_mps: 0.10
    arm_z_mps: 0.05
    arm_roll_radps: 0.60        # 34.4 deg/s
    arm_pitch_radps: 0.30       # 17.2 deg/s
    base_xy_mps: 0.30
    base_rotation_radps: 0.50   # 28.6 deg/s
    yaw_select_radps: 1.50      # 85.9 deg/s; how fast the twist turns the proposed gripper angle

# The arm's sliding-mode controller (controllers.hpp, thesis §4.1.16).
# Per axis: gain = |error| > threshold ? outer : inner; command = limit * gain * error.
# Translational gains in 1/m (the thesis's per-cm gains times 100), thresholds in m.
arm_controller:
  x: {threshold: 0.05, outer: 5.0, inner: 5.0}   # eq. 4.10
  y: {threshold: 0.25, outer: 1.0, inner: 5.0}   # eq. 4.11 (magnitudes)
  z: {threshold: 0.25, outer: 1.0, inner: 5.0}   # eq. 4.12
  # eq. 4.13, gains in 1/rad: 0.10 and 0.05 of w_lim per degree.
  roll:
    threshold: 0.2617993877991494   # 15 deg
    outer: 5.729577951308232        # 0.1 per deg
    inner: 2.864788975654116        # 0.05 per deg
  v_lim: 0.40                       # m/s, V_LIM
  w_lim: 0.6981317007977318         # rad/s = 40 deg/s
  tolerance_m: 0.005                # converged: |translation error| <= this
  tolerance_rad: 0.03490658503988659   # 2 deg
  hold_m: 0.0025                    # zero translation within this (<= tolerance_m)
  hold_rad: 0.017453292519943295    # 1 deg (<= tolerance_rad)

# The base's sliding-mode controller (controllers.hpp, thesis §4.1.17).
# REP 103 axes: forward is the thesis's e_y, lateral its e_x.
base_controller:
  forward: {threshold: 0.05, outer: 25.0, inner: 25.0}   # eq. 4.18, 1/m
  lateral: {threshold: 0.30, outer: 1.5, inner: 1.0}     # eq. 4.16, 1/m
  lateral_far_distance_m: 0.60      # eq. 4.15: far factor beyond this |ex|
  lateral_far_factor: 0.5
  lateral_near_factor: 0.15
  lateral_close_distance_m: 0.25    # eq. 4.17: close factor within this |ex|
  lateral_close_factor: 0.15        # > 0 (the thesis's 0 would leave a lateral error)
  rotation_gain: 8.594366926962348  # 1/rad = 0.15 per deg (eq. 4.19/4.24)
  rotate_within_m: 0.25             # turn only while |ex| < this (> hold_m)
  v_lim: 0.40                       # m/s
  w_lim: 0.6981317007977318         # rad/s = 40 deg/s
  tolerance_m: 0.01                 # converged: |(ex, ey)| <= this
  tolerance_rad: 0.03490658503988659   # 2 deg
  hold_m: 0.005                     # zero translation within this (<= tolerance_m)
  hold_rad: 0.017453292519943295    # 1 deg (<= tolerance_rad)
