// The control loop: on its own thread at a fixed
// rate (default 50 Hz) it reads the joystick, the active mode, the autonomous
// module's command and the safety state, and hands one command per tick to a
// sink (the ROS adapter later; a recording sink in tests). A busy GUI or a
// slow vision worker can never stall or repeat a motion command: they only
// post inputs here.
//
// Per tick, in order: a held e-stop button latches; button events (e-stop
// engages; mode button cycles the allowed modes; gripper button toggles;
// trigger confirms the manual subtask, or the yaw proposal while a yaw
// selection runs), the yaw gesture, the raw command (the autonomous one when
// set, else the manual one of the active mode), safety (safety.hpp, including
// the re-arm rule after a stop), stamp and sequence, sink, and the travel
// integral of what was sent.
//
// While the e-stop is latched the gripper holds its last state: the gripper
// button is ignored (no kGripperToggled event). An autonomous command's
// gripper acts only when safety lets its motion through (stale vision alone
// excepted): not while the e-stop is latched, not until resume() after a stop,
// not while the link is down (the change would go out when it returns).
//
// Shutdown: stop() joins the thread and then sends one final command with zero
// arm and base twists (gripper unchanged, zero_reasons = kZeroShutdown), so
// the robot is never left with the last motion command standing;
// send_final_zero() does the same for a loop stepped without its thread. The
// final zero is sent once: not again while it is still the last command sent.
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
  std::optional<Gripper> gripper;    // set: the module commands the gripper
  Clock::time_point vision_stamp{};  // capture time of the vision result it used
  double vision_max_age_s = 0.2;
};

// Where an e-stop came from (for the session record).
enum class EstopSource { kKey, kJoystick, kTopic, kSignal, kApi };
// "key", "joystick", "topic", "signal", "api".
const char* estop_source_name(EstopSource source);

// Something the operator did that the executive acts on.
struct ControlEvent {
  enum class Kind { kConfirm, kYawConfirmed, kModeChanged, kGripperToggled, kEstopEngaged, kEstopReset };
  Kind kind = Kind::kConfirm;
  double yaw_rad = 0.0;                   // kYawConfirmed: the confirmed angle
  ControlMode mode = ControlMode::kHold;  // kModeChanged: the new mode
  Clock::time_point stamp{};
  EstopSource source = EstopSource::kApi;  // kEstopEngaged: who engaged it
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
  // Autonomous motion waits for resume() (a stop cause ended, safety.hpp).
  bool awaiting_resume = false;
  std::optional<double> yaw_proposal_rad;  // while a yaw selection runs
  JoystickState joystick;
  MotionCommand last;  // the last command handed to the sink
  std::uint64_t ticks = 0;
  // The integral over time of the arm twists SENT (after safety) since the
  // loop was made: vx -> x metres, ..., wz -> radians, in the arm's command
  // frame (command.hpp). Each command counts from its tick to the next one
  // (that interval clamped to 0.1 s as the yaw gesture's). Dead reckoning
  // takes differences of it, so a zeroed command moves nothing.
  Twist arm_travel;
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
  // Joins the thread; when it was running, then sends the final zero command
  // (send_final_zero). A loop that was never started sends nothing here (its
  // sink may be gone by the time the destructor runs: call send_final_zero).
  void stop();
  // Sends a command with zero arm and base twists, the gripper unchanged and
  // zero_reasons = kZeroShutdown, unless the last command sent already was
  // that (repeated calls, and stop() after it, send nothing more; a later tick
  // that sends motion makes it due again). For the exit paths of a loop
  // stepped without its thread. Thread-safe: serialised with the ticks, so
  // nothing the thread sends can overtake it at the sink.
  void send_final_zero();
  bool running() const { return thread_.joinable(); }

  // One tick at `now`: what the thread runs, public so that tests count ticks
  // instead of timing them. Do not call while the thread runs.
  void step(Clock::time_point now);

  // Inputs (thread-safe, effective from the next tick).
  void set_allowed_modes(std::vector<ControlMode> modes);
  void set_autonomous(std::optional<AutonomousCommand> command);  // nullopt: manual
  // A drop shorter than a tick still counts: the next tick sees the link down.
  void set_link_up(bool up);
  void engage_estop(EstopSource source = EstopSource::kApi);
  // false while the e-stop button is held; a successful reset of a latched
  // e-stop queues kEstopReset (motion then waits for the re-arm rule).
  bool reset_estop();
  // Lets autonomous motion go again after a stop; false while the e-stop is
  // latched (safety.hpp).
  bool resume();
  void begin_yaw_selection(double initial_rad);
  // The gripper opens from the next tick (a trial starts with nothing held,
  // after the robot's reset opened its own gripper); false, and nothing
  // changes, while the e-stop is engaged (the gripper is frozen then).
  bool open_gripper();

  // Outputs (thread-safe).
  ControlStatus status() const;
  std::vector<ControlEvent> take_events();  // since the last call, in order (at most 1024 kept)
  TickStats tick_stats() const;

 private:
  void run();
  void push_event(ControlEvent e);
  // The helpers below run with mutex_ held.
  void engage_locked(EstopSource source, Clock::time_point stamp);
  void handle_buttons(const JoystickState& js, const std::vector<ButtonEvent>& events);
  MotionCommand raw_command(const JoystickState& js, SafetyInputs& inputs);
  void apply_module_gripper(MotionCommand& sent);
  void integrate_travel(double dt);

  const ControlLoopConfig config_;
  JoystickInput& joystick_;
  CommandSink& sink_;

  // Held for a whole tick, sink call included, and for the final zero: the
  // sink gets commands in sequence order. Taken before mutex_.
  std::mutex send_mutex_;
  mutable std::mutex mutex_;  // everything below
  SafetyMonitor safety_;
  ModeCycler modes_;
  YawSelection yaw_;
  std::optional<AutonomousCommand> autonomous_;
  bool link_up_ = false;
  bool link_dropped_ = false;  // set_link_up(false) since the last tick
  Gripper gripper_ = Gripper::kOpen;
  JoystickState joystick_state_;
  MotionCommand last_;
  std::uint64_t sequence_ = 0;
  std::optional<Clock::time_point> last_step_;
  Twist arm_travel_;
  bool final_zero_last_ = false;  // the last command sent was the final zero
  std::vector<ControlEvent> events_;
  std::vector<double> late_ms_;  // ring of recent wake-up lateness
  std::size_t late_next_ = 0;
  std::uint64_t timed_ticks_ = 0;
  std::uint64_t overruns_ = 0;

  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace vap::teleop
