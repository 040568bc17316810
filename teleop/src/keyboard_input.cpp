#include "teleop/keyboard_input.hpp"

#include <cctype>
#include <utility>

namespace vap::teleop {
namespace {

using Key = KeyboardInput::Key;

std::size_t index_of(Key key) { return static_cast<std::size_t>(key); }

// The button a key stands for; nullopt for the direction keys.
std::optional<Button> button_of(Key key) {
  switch (key) {
    case Key::kModeCycle:
      return Button::kModeCycle;
    case Key::kGripperToggle:
      return Button::kGripperToggle;
    case Key::kTrigger:
      return Button::kTrigger;
    default:
      return std::nullopt;
  }
}

}  // namespace

void KeyboardInput::set_key_locked(Key key, bool pressed, Clock::time_point now) {
  bool& held = held_[index_of(key)];
  if (held == pressed) return;
  held = pressed;
  if (const std::optional<Button> button = button_of(key)) {
    if (events_.size() >= kMaxEvents) events_.erase(events_.begin());
    events_.push_back({*button, pressed, now});
  }
}

void KeyboardInput::set_key(Key key, bool pressed) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (pressed && !focused_) return;
  set_key_locked(key, pressed, Clock::now());
}

void KeyboardInput::set_focused(bool focused) {
  const std::lock_guard<std::mutex> lock(mutex_);
  focused_ = focused;
  if (focused) return;
  const Clock::time_point now = Clock::now();
  for (std::size_t k = 0; k < kKeys; ++k) set_key_locked(static_cast<Key>(k), false, now);
}

JoystickState KeyboardInput::state() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto held = [this](Key key) { return held_[index_of(key)]; };
  const auto axis = [&held](Key minus, Key plus) { return (held(plus) ? 1.0 : 0.0) - (held(minus) ? 1.0 : 0.0); };
  JoystickState s;
  s.connected = true;
  s.device_name = kDeviceName;
  s.connection = 1;
  s.x = axis(Key::kLeft, Key::kRight);
  s.y = axis(Key::kDown, Key::kUp);
  s.twist = axis(Key::kTwistLeft, Key::kTwistRight);
  s.trigger = held(Key::kTrigger);
  s.mode_cycle = held(Key::kModeCycle);
  s.gripper_toggle = held(Key::kGripperToggle);
  s.focused = focused_;
  s.stamp = Clock::now();
  return s;
}

std::vector<ButtonEvent> KeyboardInput::take_events() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return std::exchange(events_, {});
}

std::optional<KeyboardInput::Key> key_for_letter(char c) {
  // The letters of docs/safety.md's keyboard table.
  static constexpr std::pair<char, Key> kLetters[] = {
      {'i', Key::kUp},        {'k', Key::kDown},       {'j', Key::kLeft},          {'l', Key::kRight},
      {'u', Key::kTwistLeft}, {'o', Key::kTwistRight}, {'m', Key::kModeCycle},     {'g', Key::kGripperToggle},
      {'t', Key::kTrigger},
  };
  const char lower = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const auto& [letter, key] : kLetters) {
    if (letter == lower) return key;
  }
  return std::nullopt;
}

FallbackInput::FallbackInput(JoystickInput& primary, JoystickInput& fallback)
    : primary_(primary), fallback_(fallback) {}

JoystickState FallbackInput::state() const {
  JoystickState s = primary_.state();
  const bool primary = s.connected;
  if (!primary) s = fallback_.state();
  const std::lock_guard<std::mutex> lock(mutex_);
  if (connection_ == 0 || primary != using_primary_ || s.connection != source_connection_) {
    ++connection_;
    using_primary_ = primary;
    source_connection_ = s.connection;
  }
  s.connection = connection_;
  return s;
}

std::vector<ButtonEvent> FallbackInput::take_events() {
  std::vector<ButtonEvent> primary = primary_.take_events();
  std::vector<ButtonEvent> fallback = fallback_.take_events();
  const std::lock_guard<std::mutex> lock(mutex_);
  return using_primary_ ? primary : fallback;
}

}  // namespace vap::teleop
