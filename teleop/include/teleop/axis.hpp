// Shaping of one joystick axis: the raw SDL reading to a command in [-1, 1].
// The one place in teleop where deadzone, inversion, expo and scaling are
// applied.
#pragma once

#include <cstdint>

namespace vap::teleop {

struct AxisShaping {
  double deadzone = 0.1;  // [0, 1): |normalised reading| at or below this reads exactly 0
  double scale = 1.0;     // (0, 1]: the output at full deflection
  bool invert = false;    // negate the reading before anything else
  double expo = 0.0;      // [0, 1]: 0 linear, 1 cubic, in between (1-e)·v + e·v³

  // Throws std::invalid_argument naming the field when a value is out of its
  // range or not finite, e.g. "deadzone: must be in [0, 1), got 1.5".
  void validate() const;

  bool operator==(const AxisShaping& o) const {
    return deadzone == o.deadzone && scale == o.scale && invert == o.invert && expo == o.expo;
  }
  bool operator!=(const AxisShaping& o) const { return !(*this == o); }
};

// Maps a raw SDL axis value (-32768..32767) to [-scale, scale]:
//  1. normalise: raw / 32767, so -32768 clamps to -1;
//  2. invert when asked;
//  3. deadzone with rescaling, so the output is continuous: |v| <= deadzone
//     gives exactly 0, beyond it (|v| - deadzone) / (1 - deadzone);
//  4. expo: (1 - e)·v + e·v³ (computed so that full deflection stays exactly 1);
//  5. times scale.
// Exactly 0 inside the deadzone, exactly ±scale at full deflection, odd
// (shape(-r) == -shape(r) for |r| <= 32767) and non-decreasing in raw (or
// non-increasing when inverted). Does not validate `s` (call s.validate()
// once when the configuration is loaded); never throws.
double shape_axis(std::int16_t raw, const AxisShaping& s);

}  // namespace vap::teleop
