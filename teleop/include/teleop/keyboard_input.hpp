// The keyboard as the operator's device when no joystick is connected (the
// key layout of ROS's teleop_twist_keyboard), and the input that falls back
// to it.
//
// KeyboardInput is a JoystickInput fed by the station window's key filter:
//  - held direction keys give the stick axes (joystick_state.hpp conventions,
//    so that modes.hpp maps them like a stick): I y = +1 (pushed forward: in
//    ARM XY the arm moves image-up), K y = -1, J x = -1, L x = +1 (image
//    right), U twist = -1 (counter-clockwise), O twist = +1 (clockwise).
//    Opposite keys held together cancel (0).
//  - M, G, T are the mode-cycle, gripper-toggle and trigger buttons: a press
//    and a release ButtonEvent each, and held in the state while down (the
//    newest 1024 events are kept until take_events()).
//  - Space is not one of its keys: the window engages the e-stop itself.
//  - Focus: the station window tells set_focused(). While it is not focused
//    every key is released at once (release events for held buttons, axes 0:
//    a key held while focus leaves must not stay held), presses are ignored,
//    and the state says focused = false, for which safety zeroes motion
//    (kZeroNoFocus) like a released dead-man: manual commands, and autonomous
//    ones while the operator's device is required for autonomy (the default;
//    SafetyConfig::joystick_required_for_autonomy). Focus returning is not a
//    reconnection and needs no resume: no key is held then, so the centre
//    rule is met at once. It starts not focused until the window says so.
//  - The keyboard is always present: connected, connection 1, device_name
//    "keyboard", stamped at each state() call (nothing can go stale).
//
// FallbackInput(primary, fallback) reads the primary (the SDL joystick) while
// it is connected, else the fallback (the keyboard). take_events() gives the
// events of the device the last state() call used (the control loop reads the
// state first) and discards the other's. Its connection number increments at
// every switch and at every reconnection of the device in use, so a switch is
// a (re)connection for the centre rule (safety.hpp); a switch is not a loss
// (the state never reads disconnected while the keyboard is there), so it
// needs no resume.
//
// Thread-safe: set_key/set_focused from the GUI thread, state/take_events from
// the control loop.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "teleop/joystick_state.hpp"

namespace vap::teleop {

class KeyboardInput : public JoystickInput {
 public:
  enum class Key { kUp, kDown, kLeft, kRight, kTwistLeft, kTwistRight, kModeCycle, kGripperToggle, kTrigger };
  static constexpr const char* kDeviceName = "keyboard";  // JoystickState::device_name

  // A press of a key already held, or a release of one not held, changes
  // nothing (auto-repeat is harmless). Presses are ignored while not focused.
  void set_key(Key key, bool pressed);
  void set_focused(bool focused);

  JoystickState state() const override;
  std::vector<ButtonEvent> take_events() override;

 private:
  static constexpr std::size_t kKeys = 9;
  static constexpr std::size_t kMaxEvents = 1024;
  void set_key_locked(Key key, bool pressed, Clock::time_point now);

  mutable std::mutex mutex_;
  std::array<bool, kKeys> held_{};
  bool focused_ = false;
  std::vector<ButtonEvent> events_;
};

// The documented letter of a key (case-insensitive): I/K up/down, J/L
// left/right, U/O twist left/right, M mode cycle, G gripper toggle, T
// trigger; nullopt for any other character.
std::optional<KeyboardInput::Key> key_for_letter(char c);

class FallbackInput : public JoystickInput {
 public:
  // Both must outlive this.
  FallbackInput(JoystickInput& primary, JoystickInput& fallback);

  JoystickState state() const override;
  std::vector<ButtonEvent> take_events() override;

 private:
  JoystickInput& primary_;
  JoystickInput& fallback_;
  mutable std::mutex mutex_;  // the fields below
  mutable bool using_primary_ = false;
  mutable std::uint64_t source_connection_ = 0;  // connection number of the device in use
  mutable std::uint64_t connection_ = 0;
};

}  // namespace vap::teleop
