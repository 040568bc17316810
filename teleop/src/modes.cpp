#include "teleop/modes.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vap::teleop {
namespace {

struct ModeInfo {
  ControlMode mode;
  const char* name;
  const char* label;
};

constexpr ModeInfo kModes[] = {
    {ControlMode::kHold, "hold", "HOLD"},
    {ControlMode::kArmXY, "arm_xy", "ARM XY"},
    {ControlMode::kArmZ, "arm_z", "ARM Z"},
    {ControlMode::kArmRoll, "arm_roll", "ARM ROLL"},
    {ControlMode::kArmPitch, "arm_pitch", "ARM PITCH"},
    {ControlMode::kBaseXY, "base_xy", "BASE XY"},
    {ControlMode::kBaseRotation, "base_rotation", "BASE ROTATE"},
    {ControlMode::kYawSelect, "yaw_select", "YAW SELECT"},
};

const ModeInfo& info(ControlMode mode) {
  for (const ModeInfo& m : kModes) {
    if (m.mode == mode) return m;
  }
  throw std::invalid_argument("control mode: unknown value " + std::to_string(static_cast<int>(mode)));
}

constexpr double kPi = 3.14159265358979323846;

double wrap_half_turn(double a) {
  double w = std::fmod(a, kPi);
  if (w < 0.0) w += kPi;
  return w >= kPi ? 0.0 : w;  // fmod rounding can land exactly on pi
}

}  // namespace

const char* mode_label(ControlMode mode) { return info(mode).label; }
const char* mode_name(ControlMode mode) { return info(mode).name; }

ControlMode mode_from_name(const std::string& name) {
  for (const ModeInfo& m : kModes) {
    if (name == m.name) return m.mode;
  }
  std::string known;
  for (const ModeInfo& m : kModes) known += std::string(known.empty() ? "" : ", ") + m.name;
  throw std::invalid_argument("control mode: unknown mode '" + name + "' (known: " + known + ")");
}

void ManualSpeeds::validate() const {
  const std::pair<const char*, double> fields[] = {
      {"arm_xy_mps", arm_xy_mps},           {"arm_z_mps", arm_z_mps},
      {"arm_roll_radps", arm_roll_radps},   {"arm_pitch_radps", arm_pitch_radps},
      {"base_xy_mps", base_xy_mps},         {"base_rotation_radps", base_rotation_radps},
      {"yaw_select_radps", yaw_select_radps},
  };
  for (const auto& [key, value] : fields) {
    if (!(std::isfinite(value) && value > 0.0)) {
      throw std::invalid_argument(std::string("ManualSpeeds.") + key + ": must be finite and > 0");
    }
  }
}

ManualMotion manual_motion(ControlMode mode, const StickAxes& axes, const ManualSpeeds& speeds) {
  ManualMotion m;
  switch (mode) {
    case ControlMode::kArmXY:
      m.arm.vx = axes.x * speeds.arm_xy_mps;
      m.arm.vy = -axes.y * speeds.arm_xy_mps;
      break;
    case ControlMode::kArmZ:
      m.arm.vz = -axes.y * speeds.arm_z_mps;
      break;
    case ControlMode::kArmRoll:
      m.arm.wz = axes.twist * speeds.arm_roll_radps;
      break;
    case ControlMode::kArmPitch:
      m.arm.wy = axes.y * speeds.arm_pitch_radps;
      break;
    case ControlMode::kBaseXY:
      m.base.vx = axes.y * speeds.base_xy_mps;
      m.base.vy = -axes.x * speeds.base_xy_mps;
      break;
    case ControlMode::kBaseRotation:
      m.base.wz = -axes.twist * speeds.base_rotation_radps;
      break;
    case ControlMode::kHold:
    case ControlMode::kYawSelect:
      break;
  }
  return m;
}

ModeCycler::ModeCycler() : allowed_{ControlMode::kHold} {}

void ModeCycler::set_allowed(std::vector<ControlMode> modes) {
  const ControlMode current = active();
  std::vector<ControlMode> unique;
  for (const ControlMode m : modes) {
    info(m);  // rejects values outside the enum
    if (std::find(unique.begin(), unique.end(), m) == unique.end()) unique.push_back(m);
  }
  if (std::find(unique.begin(), unique.end(), ControlMode::kHold) == unique.end()) unique.push_back(ControlMode::kHold);
  allowed_ = std::move(unique);
  const auto kept = std::find(allowed_.begin(), allowed_.end(), current);
  index_ = kept != allowed_.end() ? static_cast<std::size_t>(kept - allowed_.begin()) : 0;
}

ControlMode ModeCycler::cycle() {
  index_ = (index_ + 1) % allowed_.size();
  return active();
}

void YawSelection::begin(double initial_rad) {
  active_ = true;
  angle_ = std::isfinite(initial_rad) ? wrap_half_turn(initial_rad) : 0.0;
}

void YawSelection::update(double twist, double rate_radps, double dt_s) {
  if (!active_ || !std::isfinite(twist) || !std::isfinite(rate_radps) || !std::isfinite(dt_s)) return;
  angle_ = wrap_half_turn(angle_ - twist * rate_radps * dt_s);
}

std::optional<double> YawSelection::confirm() {
  if (!active_) return std::nullopt;
  active_ = false;
  return angle_;
}

}  // namespace vap::teleop
