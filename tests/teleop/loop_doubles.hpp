// Test doubles around the control loop: a scripted joystick (the
// JoystickInput interface without SDL) and a sink that records every command
// it is handed. Both are thread-safe, for tests that run the loop's thread.
#pragma once

#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "teleop/control_loop.hpp"
#include "teleop/joystick_state.hpp"

namespace vap::teleop::test_support {

class ScriptedJoystick : public JoystickInput {
 public:
  JoystickState state() const override {
    const std::lock_guard<std::mutex> lock(mutex_);
    JoystickState s = state_;
    s.stamp = stamp_override_ ? *stamp_override_ : Clock::now();
    return s;
  }
  std::vector<ButtonEvent> take_events() override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(events_, {});
  }
  // A press and its release.
  void press(Button b) {
    const std::lock_guard<std::mutex> lock(mutex_);
    events_.push_back({b, true, Clock::now()});
    events_.push_back({b, false, Clock::now()});
  }
  void set(double x, double y, double twist) {
    const std::lock_guard<std::mutex> lock(mutex_);
    state_.x = x;
    state_.y = y;
    state_.twist = twist;
  }
  // Connecting again counts a new connection, as JoystickService does.
  void connect(bool on) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (on && !state_.connected) ++state_.connection;
    state_.connected = on;
  }
  void freeze_stamp(Clock::time_point t) {
    const std::lock_guard<std::mutex> lock(mutex_);
    stamp_override_ = t;
  }

 private:
  mutable std::mutex mutex_;
  JoystickState state_;
  std::vector<ButtonEvent> events_;
  std::optional<Clock::time_point> stamp_override_;
};

class RecordingSink : public CommandSink {
 public:
  void send(const MotionCommand& c) override {
    const std::lock_guard<std::mutex> lock(mutex_);
    commands_.push_back(c);
  }
  std::vector<MotionCommand> commands() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }
  std::size_t size() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return commands_.size();
  }
  MotionCommand last() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return commands_.back();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<MotionCommand> commands_;
};

}  // namespace vap::teleop::test_support
