#include "teleop/axis.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace vap::teleop {

namespace {

std::string number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

void AxisShaping::validate() const {
  // Written so that NaN fails every check.
  if (!(deadzone >= 0.0 && deadzone < 1.0)) {
    throw std::invalid_argument("deadzone: must be in [0, 1), got " + number(deadzone));
  }
  if (!(scale > 0.0 && scale <= 1.0)) {
    throw std::invalid_argument("scale: must be in (0, 1], got " + number(scale));
  }
  if (!(expo >= 0.0 && expo <= 1.0)) {
    throw std::invalid_argument("expo: must be in [0, 1], got " + number(expo));
  }
}

double shape_axis(std::int16_t raw, const AxisShaping& s) {
  double v = std::max(-1.0, static_cast<double>(raw) / 32767.0);
  if (s.invert) v = -v;
  double a = std::fabs(v);
  if (!(a > s.deadzone)) return 0.0;  // also a NaN deadzone reads 0
  a = std::min(1.0, (a - s.deadzone) / (1.0 - s.deadzone));
  // (1-e)·a + e·a³ written as a + e·(a³ - a): exactly 1 at a == 1 for every e.
  a = a + s.expo * (a * a * a - a);
  return std::copysign(a * s.scale, v);
}

}  // namespace vap::teleop
