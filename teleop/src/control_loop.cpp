#include "teleop/control_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace vap::teleop {
namespace {

constexpr std::size_t kMaxEvents = 1024;
constexpr std::size_t kLatenessSamples = 4096;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

const char* estop_source_name(EstopSource source) {
  switch (source) {
    case EstopSource::kKey:
      return "key";
    case EstopSource::kJoystick:
      return "joystick";
    case EstopSource::kTopic:
      return "topic";
    case EstopSource::kSignal:
      return "signal";
    case EstopSource::kApi:
      return "api";
  }
  return "api";
}

void ControlLoopConfig::validate() const {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0 && rate_hz <= 1000.0)) {
    throw std::invalid_argument("ControlLoopConfig.rate_hz: must be in (0, 1000]");
  }
  safety.validate();
  speeds.validate();
}

ControlLoop::ControlLoop(ControlLoopConfig config, JoystickInput& joystick, CommandSink& sink)
    : config_((config.validate(), std::move(config))), joystick_(joystick), sink_(sink), safety_(config_.safety) {}

ControlLoop::~ControlLoop() { stop(); }

void ControlLoop::push_event(ControlEvent e) {
  if (events_.size() >= kMaxEvents) events_.erase(events_.begin());
  events_.push_back(e);
}

void ControlLoop::engage_locked(EstopSource source, Clock::time_point stamp) {
  if (!safety_.estopped()) {
    ControlEvent e{ControlEvent::Kind::kEstopEngaged, 0.0, modes_.active(), stamp};
    e.source = source;
    push_event(e);
  }
  safety_.engage_estop();
}

void ControlLoop::handle_buttons(const JoystickState& js, const std::vector<ButtonEvent>& events) {
  // A held e-stop button latches before anything else this tick is applied.
  if (js.connected && js.estop) engage_locked(EstopSource::kJoystick, js.stamp);
  for (const ButtonEvent& b : events) {
    if (!b.pressed) continue;
    switch (b.button) {
      case Button::kEstop:
        engage_locked(EstopSource::kJoystick, b.stamp);
        break;
      case Button::kModeCycle:
        push_event({ControlEvent::Kind::kModeChanged, 0.0, modes_.cycle(), b.stamp});
        break;
      case Button::kGripperToggle:
        if (safety_.estopped()) break;  // the gripper holds its state while stopped
        gripper_ = gripper_ == Gripper::kOpen ? Gripper::kClosed : Gripper::kOpen;
        push_event({ControlEvent::Kind::kGripperToggled, 0.0, modes_.active(), b.stamp});
        break;
      case Button::kTrigger:
        if (const std::optional<double> angle = yaw_.confirm()) {
          push_event({ControlEvent::Kind::kYawConfirmed, *angle, modes_.active(), b.stamp});
        } else {
          push_event({ControlEvent::Kind::kConfirm, 0.0, modes_.active(), b.stamp});
        }
        break;
      case Button::kDeadman:
        break;
    }
  }
}

MotionCommand ControlLoop::raw_command(const JoystickState& js, SafetyInputs& inputs) {
  MotionCommand command;
  if (autonomous_) {
    command.arm = autonomous_->arm;
    command.base = autonomous_->base;
    command.source = CommandSource::kAutonomous;
    inputs.vision_stamp = autonomous_->vision_stamp;
    inputs.vision_max_age_s = autonomous_->vision_max_age_s;
  } else if (modes_.active() != ControlMode::kHold && modes_.active() != ControlMode::kYawSelect) {
    const ManualMotion m = manual_motion(modes_.active(), StickAxes{js.x, js.y, js.twist}, config_.speeds);
    command.arm = m.arm;
    command.base = m.base;
    command.source = CommandSource::kManual;
  }
  command.gripper = gripper_;
  return command;
}

void ControlLoop::apply_module_gripper(MotionCommand& sent) {
  // The module's gripper acts only when its motion may: not while stopped,
  // before the operator resumes, without the link (the change would go out at
  // the link's return) or without the operator's device. Stale vision alone
  // does not hold it: a grasp closes on the frame it was planned from.
  if (sent.source == CommandSource::kAutonomous && autonomous_->gripper &&
      (sent.zero_reasons & ~std::uint32_t{kZeroVisionStale}) == kZeroNone) {
    gripper_ = *autonomous_->gripper;
  }
  sent.gripper = gripper_;
}

void ControlLoop::integrate_travel(double dt) {
  // The command sent at the previous tick acted until this one.
  arm_travel_ = add_travel(arm_travel_, last_.arm, dt);
}

void ControlLoop::step(Clock::time_point now) {
  const std::lock_guard<std::mutex> sending(send_mutex_);
  const JoystickState js = joystick_.state();
  const std::vector<ButtonEvent> presses = joystick_.take_events();
  MotionCommand command;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    joystick_state_ = js;
    handle_buttons(js, presses);
    const double dt = last_step_ ? std::clamp(seconds_between(*last_step_, now), 0.0, 0.1) : 0.0;
    last_step_ = now;
    integrate_travel(dt);
    if (js.connected && modes_.active() == ControlMode::kYawSelect) {
      yaw_.update(js.twist, config_.speeds.yaw_select_radps, dt);
    }

    SafetyInputs inputs;
    inputs.now = now;
    inputs.joystick = js;
    inputs.link_up = link_up_ && !link_dropped_;
    link_dropped_ = false;
    command = safety_.apply(raw_command(js, inputs), inputs);
    apply_module_gripper(command);
    command.stamp = Clock::now();
    command.sequence = ++sequence_;
    last_ = command;
    final_zero_last_ = false;
  }
  sink_.send(command);
}

void ControlLoop::send_final_zero() {
  const std::lock_guard<std::mutex> sending(send_mutex_);
  MotionCommand command;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (final_zero_last_) return;
    final_zero_last_ = true;
    command.gripper = gripper_;
    command.zero_reasons = kZeroShutdown;
    command.stamp = Clock::now();
    command.sequence = ++sequence_;
    last_ = command;
  }
  sink_.send(command);
}

void ControlLoop::set_allowed_modes(std::vector<ControlMode> modes) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const ControlMode before = modes_.active();
  modes_.set_allowed(std::move(modes));
  if (modes_.active() != ControlMode::kYawSelect) yaw_.confirm();  // leaving the gesture abandons it
  if (modes_.active() != before) push_event({ControlEvent::Kind::kModeChanged, 0.0, modes_.active(), Clock::now()});
}

void ControlLoop::set_autonomous(std::optional<AutonomousCommand> command) {
  const std::lock_guard<std::mutex> lock(mutex_);
  autonomous_ = std::move(command);
}

void ControlLoop::set_link_up(bool up) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!up) link_dropped_ = true;
  link_up_ = up;
}

void ControlLoop::engage_estop(EstopSource source) {
  const std::lock_guard<std::mutex> lock(mutex_);
  engage_locked(source, Clock::now());
}

bool ControlLoop::reset_estop() {
  const std::lock_guard<std::mutex> lock(mutex_);
  const bool was = safety_.estopped();
  if (!safety_.reset_estop(joystick_.state())) return false;
  if (was) push_event({ControlEvent::Kind::kEstopReset, 0.0, modes_.active(), Clock::now()});
  return true;
}

bool ControlLoop::resume() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return safety_.resume();
}

void ControlLoop::begin_yaw_selection(double initial_rad) {
  const std::lock_guard<std::mutex> lock(mutex_);
  yaw_.begin(initial_rad);
}

bool ControlLoop::open_gripper() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (safety_.estopped()) return false;
  gripper_ = Gripper::kOpen;
  return true;
}

ControlStatus ControlLoop::status() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  ControlStatus s;
  s.mode = modes_.active();
  s.allowed_modes = modes_.allowed();
  s.gripper = gripper_;
  s.estop = safety_.estopped();
  s.autonomous = autonomous_.has_value();
  s.link_up = link_up_;
  s.awaiting_resume = safety_.awaiting_resume();
  if (yaw_.active()) s.yaw_proposal_rad = yaw_.proposal_rad();
  s.joystick = joystick_state_;
  s.last = last_;
  s.ticks = sequence_;
  s.arm_travel = arm_travel_;
  return s;
}

std::vector<ControlEvent> ControlLoop::take_events() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return std::exchange(events_, {});
}

TickStats ControlLoop::tick_stats() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  TickStats s;
  s.ticks = timed_ticks_;
  s.overruns = overruns_;
  s.p50_late_ms = percentile(late_ms_, 0.5);
  s.p99_late_ms = percentile(late_ms_, 0.99);
  s.max_late_ms = late_ms_.empty() ? 0.0 : *std::max_element(late_ms_.begin(), late_ms_.end());
  return s;
}

void ControlLoop::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void ControlLoop::stop() {
  stop_ = true;
  if (!thread_.joinable()) return;
  thread_.join();
  send_final_zero();
}

void ControlLoop::run() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / config_.rate_hz));
  Clock::time_point next = Clock::now();
  while (!stop_) {
    std::this_thread::sleep_until(next);
    const Clock::time_point woke = Clock::now();
    step(woke);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      const double late = 1e3 * seconds_between(next, woke);
      if (late_ms_.size() < kLatenessSamples) {
        late_ms_.push_back(late);
      } else {
        late_ms_[late_next_] = late;
        late_next_ = (late_next_ + 1) % kLatenessSamples;
      }
      ++timed_ticks_;
    }
    next += period;
    // A tick that overran whole periods skips their slots instead of
    // bursting to catch up (a burst would repeat stale commands).
    const Clock::time_point after = Clock::now();
    if (after > next + period) {
      const auto missed = (after - next) / period;
      next += missed * period;
      const std::lock_guard<std::mutex> lock(mutex_);
      overruns_ += static_cast<std::uint64_t>(missed);
    }
  }
}

}  // namespace vap::teleop
