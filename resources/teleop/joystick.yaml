# Default joystick mapping of the VAP station's teleop. Must equal
# vap::teleop::JoystickMapping{} (tests/teleop/mapping_test.cpp checks it).
# Format: see teleop/include/teleop/mapping.hpp.
format: vap-joystick/1

# Which device to open: exactly one of index (SDL device index), name
# (case-insensitive substring of the device name) or guid (32 hex digits).
device:
  index: 0

# Shaping: deadzone in [0, 1), scale in (0, 1], expo in [0, 1] (0 linear,
# 1 cubic), invert true/false. Sign conventions after shaping: +x stick right,
# +y stick pushed forward (SDL reads that as negative, hence invert), +twist
# clockwise seen from above.
axes:
  x:
    index: 0
    deadzone: 0.1
    scale: 1.0
    invert: false
    expo: 0.0
  y:
    index: 1
    deadzone: 0.1
    scale: 1.0
    invert: true
    expo: 0.0
  twist:
    index: 2
    deadzone: 0.15
    scale: 1.0
    invert: false
    expo: 0.0

# SDL button indices, all different. deadman is optional: when given, motion
# is allowed only while that button is held.
buttons:
  trigger: 0
  mode_cycle: 1
  gripper_toggle: 2
  estop: 3
