// The control loop (issue 4, deliverable 6): on its own thread at a fixed
// rate (default 50 Hz) it reads the joystick, the active mode, the autonomous
// module's command and the safety state, and hands one command per tick to a
// sink (the ROS adapter later; a recording sink in tests). A busy GUI or a
// slow vision worker can never stall or repeat a motion command: they only
// post inputs here.
//
// Per tick, in order: button events (e-stop engages; mode button cycles the
// allowed modes; gripper button toggles; trigger confirms the manual subtask,
// or the yaw proposal while a yaw selection runs), the yaw gesture, the raw
// command (the autonomous one when set, else the manual one of the active
// mode), safety (safety.hpp), stamp and sequence, sink.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "teleop/command.hpp"
#include "teleop/joystick_state.hpp"
#include "teleop/modes.hpp"
#include "teleop/safety.hpp"

namespace vap::teleop {

class CommandSink {
 public:
  virtual ~CommandSink() = default;
  // Called from the loop's thread once per tick; must not block for long.
  virtual void send(const MotionCommand& command) = 0;
};

// What an autonomous module wants this tick (its controller's output).
struct AutonomousCommand {
  Twist arm;
  Twist base;
  std::optional<Gripper> gripper;  // set: the module commands the gripper
  Clock::time_point vision_stamp{};  // capture time of the vision result it used
  double vision_max_age_s = 0.2;
};

// Something the operator did that the executive acts on.
struct ControlEvent {
  enum class Kind { kConfirm, kYawConfirmed, kModeChanged, kGripperToggled, kEstopEngaged };
  Kind kind = Kind::kConfirm;
  double yaw_rad = 0.0;  // kYawConfirmed: the confirmed angle
  ControlMode mode = ControlMode::kHold;  // kModeChanged: the new mode
  Clock::time_point stamp{};
};

struct ControlLoopConfig {
  double rate_hz = 50.0;  // (0, 1000]
  SafetyConfig safety;
  ManualSpeeds speeds;
  // Throws std::invalid_argument naming the key.
  void validate() const;
};

struct ControlStatus {
  ControlMode mode = ControlMode::kHold;
  std::vector<ControlMode> allowed_modes;
  Gripper gripper = Gripper::kOpen;
  bool estop = false;
  bool autonomous = false;
  bool link_up = false;
  std::optional<double> yaw_proposal_rad;  // while a yaw selection runs
  JoystickState joystick;
  MotionCommand last;  // the last command handed to the sink
  std::uint64_t ticks = 0;
};

// Lateness of the loop's wake-ups against their schedule (the thread only).
struct TickStats {
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;  // ticks that started a whole period late (skipped slots)
  double p50_late_ms = 0.0, p99_late_ms = 0.0, max_late_ms = 0.0;
};

class ControlLoop {
 public:
  // The joystick and sink must outlive the loop. Throws std::invalid_argument
  // for an invalid config.
  ControlLoop(ControlLoopConfig config, JoystickInput& joystick, CommandSink& sink);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  void start();  // runs step() on its own thread at rate_hz; no-op if running
  void stop();   // joins; sends nothing more
  bool running() const { return thread_.joinable(); }

  // One tick at `now`: what the thread runs, public so that tests count ticks
  // instead of timing them. Do not call while the thread runs.
  void step(Clock::time_point now);

  // Inputs (thread-safe, effective from the next tick).
  void set_allowed_modes(std::vector<ControlMode> modes);
  void set_autonomous(std::optional<AutonomousCommand> command);  // nullopt: manual
  void set_link_up(bool up);
  void engage_estop();
  bool reset_estop();  // false while the e-stop button is held
  void begin_yaw_selection(double initial_rad);

  // Outputs (thread-safe).
  ControlStatus status() const;
  std::vector<ControlEvent> take_events();  // since the last call, in order (at most 1024 kept)
  TickStats tick_stats() const;

 private:
  void run();
  void push_event(ControlEvent e);

  const ControlLoopConfig config_;
  JoystickInput& joystick_;
  CommandSink& sink_;

  mutable std::mutex mutex_;  // everything below
  SafetyMonitor safety_;
  ModeCycler modes_;
  YawSelection yaw_;
  std::optional<AutonomousCommand> autonomous_;
  bool link_up_ = false;
  Gripper gripper_ = Gripper::kOpen;
  JoystickState joystick_state_;
  MotionCommand last_;
  std::uint64_t sequence_ = 0;
  std::optional<Clock::time_point> last_step_;
  std::vector<ControlEvent> events_;
  std::vector<double> late_ms_;  // ring of recent wake-up lateness
  std::size_t late_next_ = 0;
  std::uint64_t timed_ticks_ = 0;
  std::uint64_t overruns_ = 0;

  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace vap::teleop
