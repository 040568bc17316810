#include "teleop/safety.hpp"

#include <cmath>
#include <cstdio>
#include <iterator>
#include <stdexcept>
#include <string>

namespace vap::teleop {
namespace {

bool finite(const Twist& t) {
  return std::isfinite(t.vx) && std::isfinite(t.vy) && std::isfinite(t.vz) && std::isfinite(t.wx) &&
         std::isfinite(t.wy) && std::isfinite(t.wz);
}

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("SafetyConfig.") + key + ": " + what);
}

}  // namespace

void SafetyConfig::validate() const {
  require(std::isfinite(v_lim_mps) && v_lim_mps >= 0.0, "v_lim_mps", "must be finite and >= 0");
  require(std::isfinite(w_lim_radps) && w_lim_radps >= 0.0, "w_lim_radps", "must be finite and >= 0");
  require(std::isfinite(joystick_max_age_s) && joystick_max_age_s > 0.0, "joystick_max_age_s",
          "must be finite and > 0");
  require(std::isfinite(centre_tolerance) && centre_tolerance >= 0.0 && centre_tolerance < 1.0, "centre_tolerance",
          "must be in [0, 1)");
}

Twist clamp_twist(const Twist& t, double v_max, double w_max) {
  Twist out = t;
  const double v = std::sqrt(t.vx * t.vx + t.vy * t.vy + t.vz * t.vz);
  if (v > v_max) {
    const double k = v_max / v;
    out.vx *= k;
    out.vy *= k;
    out.vz *= k;
  }
  const double w = std::sqrt(t.wx * t.wx + t.wy * t.wy + t.wz * t.wz);
  if (w > w_max) {
    const double k = w_max / w;
    out.wx *= k;
    out.wy *= k;
    out.wz *= k;
  }
  return out;
}

SafetyMonitor::SafetyMonitor(SafetyConfig config) : config_((config.validate(), config)) {}

bool SafetyMonitor::reset_estop(const JoystickState& joystick) {
  if (joystick.connected && joystick.estop) return false;
  if (estop_) rearm(true);
  estop_ = false;
  return true;
}

bool SafetyMonitor::resume() {
  if (estop_) return false;
  awaiting_resume_ = false;
  return true;
}

void SafetyMonitor::rearm(bool needs_resume) {
  centre_after_stop_ = true;
  if (needs_resume) awaiting_resume_ = true;
}

bool SafetyMonitor::centred(const JoystickState& js) const {
  return std::abs(js.x) <= config_.centre_tolerance && std::abs(js.y) <= config_.centre_tolerance &&
         std::abs(js.twist) <= config_.centre_tolerance;
}

// The ends of stop causes (re-arm), then the centre rule's observations.
void SafetyMonitor::observe(const SafetyInputs& in) {
  const JoystickState& js = in.joystick;
  if (js.connected && js.estop) estop_ = true;  // a held e-stop button latches even if its event was missed

  if (in.link_up && !link_was_up_ && link_ever_up_) rearm(true);
  link_ever_up_ = link_ever_up_ || in.link_up;
  link_was_up_ = in.link_up;

  if (!js.connected && stick_was_connected_) stick_lost_ = true;
  if (js.connected && stick_lost_) {
    stick_lost_ = false;
    rearm(config_.joystick_required_for_autonomy);
  }
  stick_was_connected_ = js.connected;

  // With no stick connected nothing can be held over: the centre rule after a
  // stop is met (a stick connected later meets the connection's own rule).
  if (!js.connected) centre_after_stop_ = false;
  if (js.connected && centred(js)) {
    centred_connection_ = js.connection;
    centre_after_stop_ = false;
  }
}

std::uint32_t SafetyMonitor::reasons_for(const MotionCommand& command, const SafetyInputs& in) const {
  const JoystickState& js = in.joystick;
  const bool joystick_fresh = js.connected && seconds_between(js.stamp, in.now) <= config_.joystick_max_age_s;
  const bool manual = command.source == CommandSource::kManual;
  const bool autonomous = command.source == CommandSource::kAutonomous;
  const bool needs_joystick = manual || (autonomous && config_.joystick_required_for_autonomy);

  std::uint32_t reasons = kZeroNone;
  if (estop_) reasons |= kZeroEstop;
  if (config_.require_deadman && !(js.connected && js.deadman)) reasons |= kZeroDeadman;
  if (needs_joystick && !js.connected) reasons |= kZeroJoystickLost;
  if (needs_joystick && js.connected && !joystick_fresh) reasons |= kZeroJoystickStale;
  if (needs_joystick && js.connected && !js.focused) reasons |= kZeroNoFocus;
  if ((manual && js.connected && js.connection != centred_connection_) ||
      ((manual || autonomous) && centre_after_stop_)) {
    reasons |= kZeroAwaitingCentre;
  }
  if (autonomous && awaiting_resume_) reasons |= kZeroAwaitingResume;
  if (autonomous && (!in.vision_stamp || seconds_between(*in.vision_stamp, in.now) > in.vision_max_age_s ||
                     !std::isfinite(in.vision_max_age_s))) {
    reasons |= kZeroVisionStale;
  }
  if (!in.link_up) reasons |= kZeroLinkDown;
  if (!finite(command.arm) || !finite(command.base)) reasons |= kZeroInvalid;
  return reasons;
}

MotionCommand SafetyMonitor::apply(MotionCommand command, const SafetyInputs& in) {
  observe(in);
  const std::uint32_t reasons = reasons_for(command, in);
  if (reasons != kZeroNone) {
    command.arm = Twist{};
    command.base = Twist{};
  } else {
    command.arm = clamp_twist(command.arm, config_.v_lim_mps, config_.w_lim_radps);
    command.base = clamp_twist(command.base, config_.v_lim_mps, config_.w_lim_radps);
  }
  command.zero_reasons = reasons;
  return command;
}

std::string zero_reason_names(std::uint32_t reasons) {
  static constexpr const char* kNames[] = {"estop",           "deadman",   "joystick_lost",   "joystick_stale",
                                           "vision_stale",    "link_down", "awaiting_centre", "invalid",
                                           "awaiting_resume", "shutdown",  "no_focus"};
  std::string out;
  for (std::uint32_t bit = 0; bit < 32; ++bit) {
    if ((reasons & (1u << bit)) == 0) continue;
    if (!out.empty()) out += ",";
    if (bit < std::size(kNames)) {
      out += kNames[bit];
    } else {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%x", 1u << bit);
      out += hex;
    }
  }
  return out;
}

std::string zero_reason_text(std::uint32_t reasons) {
  // Most important first: what stops everything, then what the operator's
  // device needs, then what the operator must do, then the automatic checks.
  static constexpr struct {
    std::uint32_t bit;
    const char* words;
  } kTexts[] = {
      {kZeroShutdown, "Station stopped: robot halted"},
      {kZeroEstop, "E-STOP engaged: Ctrl+R resets"},
      {kZeroLinkDown, "Robot link down"},
      {kZeroJoystickLost, "Joystick lost: reconnect it"},
      {kZeroJoystickStale, "Joystick not responding"},
      {kZeroNoFocus, "Station window not focused"},
      {kZeroDeadman, "Hold the dead-man button"},
      {kZeroAwaitingCentre, "Release the stick to centre"},
      {kZeroAwaitingResume, "Press R to resume the robot"},
      {kZeroVisionStale, "Camera view too old: waiting for vision"},
      {kZeroInvalid, "Invalid command rejected"},
  };
  std::string out;
  for (const auto& t : kTexts) {
    if ((reasons & t.bit) == 0) continue;
    if (!out.empty()) out += "; ";
    out += t.words;
  }
  return out;
}

}  // namespace vap::teleop
