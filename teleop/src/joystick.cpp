#include "teleop/joystick.hpp"

#include <SDL.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <stdexcept>
#include <utility>

namespace vap::teleop {

namespace {

constexpr int kWaitMs = 10;                   // SDL_WaitEventTimeout per loop iteration
constexpr int kMaxEventsPerIteration = 4096;  // so the stamp keeps moving under an event flood
constexpr std::size_t kRoles = 5;             // Button values

std::atomic<bool> g_service_exists{false};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

JoystickMapping validated(JoystickMapping mapping) {
  mapping.validate();
  return mapping;
}

bool matches(const DeviceSelector& selector, int device_index) {
  if (const auto* by_index = std::get_if<DeviceByIndex>(&selector)) return by_index->index == device_index;
  if (const auto* by_name = std::get_if<DeviceByName>(&selector)) {
    const char* name = SDL_JoystickNameForIndex(device_index);
    return name != nullptr && lower(name).find(lower(by_name->substring)) != std::string::npos;
  }
  const auto& by_guid = std::get<DeviceByGuid>(selector);
  char text[33] = {};
  SDL_JoystickGetGUIDString(SDL_JoystickGetDeviceGUID(device_index), text, sizeof text);
  return lower(text) == lower(by_guid.guid);
}

bool& held_field(JoystickState& s, Button b) {
  switch (b) {
    case Button::kTrigger:
      return s.trigger;
    case Button::kModeCycle:
      return s.mode_cycle;
    case Button::kGripperToggle:
      return s.gripper_toggle;
    case Button::kEstop:
      return s.estop;
    case Button::kDeadman:
      break;
  }
  return s.deadman;
}

}  // namespace

JoystickService::JoystickService(JoystickMapping mapping, std::size_t event_capacity)
    : mapping_(validated(std::move(mapping))), event_capacity_(event_capacity) {
  if (event_capacity_ == 0) throw std::invalid_argument("JoystickService: event_capacity must be at least 1");
  if (g_service_exists.exchange(true)) {
    throw std::logic_error("JoystickService: another instance exists (SDL's event queue is process-wide)");
  }
  thread_ = std::thread([this] { run(); });
  std::unique_lock<std::mutex> lock(mutex_);
  started_cv_.wait(lock, [this] { return started_; });
  if (!start_error_.empty()) {
    const std::string error = start_error_;
    lock.unlock();
    thread_.join();
    g_service_exists = false;
    throw std::runtime_error("JoystickService: SDL_InitSubSystem(SDL_INIT_JOYSTICK) failed: " + error);
  }
}

JoystickService::~JoystickService() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  g_service_exists = false;
}

JoystickState JoystickService::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

std::vector<ButtonEvent> JoystickService::take_events() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<ButtonEvent> out(events_.begin(), events_.end());
  events_.clear();
  return out;
}

std::uint64_t JoystickService::dropped_events() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

// Everything below runs on the service thread, the only one of the service
// that calls SDL.
void JoystickService::run() {
  SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, "1");
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  if (SDL_InitSubSystem(SDL_INIT_JOYSTICK) != 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    start_error_ = SDL_GetError();
    if (start_error_.empty()) start_error_ = "unknown SDL error";
    started_ = true;
    started_cv_.notify_all();
    SDL_TLSCleanup();
    return;
  }

  // The roles, in Button order, with the device button each one reads (-1: none).
  const std::array<int, kRoles> button_index = {mapping_.buttons.trigger, mapping_.buttons.mode_cycle,
                                                mapping_.buttons.gripper_toggle, mapping_.buttons.estop,
                                                mapping_.buttons.deadman.value_or(-1)};
  SDL_Joystick* joystick = nullptr;
  SDL_JoystickID instance = -1;
  std::array<bool, kRoles> held{};  // as last reported

  // Records a change of a role's button; the caller holds mutex_.
  auto set_button_locked = [&](std::size_t role, bool pressed, Clock::time_point now) {
    if (held[role] == pressed) return;
    held[role] = pressed;
    const auto button = static_cast<Button>(role);
    held_field(state_, button) = pressed;
    if (events_.size() >= event_capacity_) {
      events_.pop_front();
      ++dropped_;
    }
    events_.push_back({button, pressed, now});
  };
  auto set_button = [&](std::size_t role, bool pressed, Clock::time_point now) {
    std::lock_guard<std::mutex> lock(mutex_);
    set_button_locked(role, pressed, now);
  };

  auto try_open = [&] {
    if (joystick != nullptr) return;
    const int count = SDL_NumJoysticks();
    for (int i = 0; i < count; ++i) {
      if (!matches(mapping_.device, i)) continue;
      SDL_Joystick* opened = SDL_JoystickOpen(i);
      if (opened == nullptr) continue;
      joystick = opened;
      instance = SDL_JoystickInstanceID(opened);
      const char* name = SDL_JoystickName(opened);
      std::lock_guard<std::mutex> lock(mutex_);
      state_.connected = true;
      ++state_.connection;
      state_.device_name = name != nullptr ? name : "";
      return;
    }
  };

  // The device is gone: everything released and zero in one step.
  auto lose = [&] {
    SDL_JoystickClose(joystick);
    joystick = nullptr;
    instance = -1;
    const Clock::time_point now = Clock::now();
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t role = 0; role < kRoles; ++role) set_button_locked(role, false, now);
    state_.connected = false;
    state_.device_name.clear();
    state_.x = state_.y = state_.twist = 0.0;
    state_.stamp = now;
  };

  auto handle = [&](const SDL_Event& event) {
    switch (event.type) {
      case SDL_JOYDEVICEADDED:
        try_open();
        break;
      case SDL_JOYDEVICEREMOVED:
        if (joystick != nullptr && event.jdevice.which == instance) lose();
        break;
      case SDL_JOYBUTTONDOWN:
      case SDL_JOYBUTTONUP:
        if (joystick == nullptr || event.jbutton.which != instance) break;
        for (std::size_t role = 0; role < kRoles; ++role) {
          if (button_index[role] == event.jbutton.button) {
            set_button(role, event.jbutton.state == SDL_PRESSED, Clock::now());
          }
        }
        break;
      default:
        break;
    }
  };

  auto axis = [&](const AxisMapping& a) {
    const Sint16 raw = a.index < SDL_JoystickNumAxes(joystick) ? SDL_JoystickGetAxis(joystick, a.index) : Sint16{0};
    return shape_axis(raw, a.shaping);
  };

  try_open();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_.stamp = Clock::now();
    started_ = true;
  }
  started_cv_.notify_all();

  while (!stop_) {
    SDL_Event event;
    bool drained = true;
    if (SDL_WaitEventTimeout(&event, kWaitMs) != 0) {
      handle(event);
      int handled = 1;
      while (SDL_PollEvent(&event) != 0) {
        handle(event);
        if (++handled >= kMaxEventsPerIteration) {
          drained = false;
          break;
        }
      }
    }
    if (joystick != nullptr && !SDL_JoystickGetAttached(joystick)) lose();  // in case the event was lost

    const Clock::time_point now = Clock::now();
    if (joystick != nullptr && drained) {
      // Every event of the last pump has been handled, so the device's state
      // and `held` agree unless an event was lost or came before the device
      // was opened (e.g. a button already held): report the difference.
      const int buttons = SDL_JoystickNumButtons(joystick);
      for (std::size_t role = 0; role < kRoles; ++role) {
        const int index = button_index[role];
        set_button(role, index >= 0 && index < buttons && SDL_JoystickGetButton(joystick, index) != 0, now);
      }
    }
    double x = 0.0, y = 0.0, twist = 0.0;
    if (joystick != nullptr) {
      x = axis(mapping_.x);
      y = axis(mapping_.y);
      twist = axis(mapping_.twist);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    state_.x = x;
    state_.y = y;
    state_.twist = twist;
    state_.stamp = now;
  }

  if (joystick != nullptr) SDL_JoystickClose(joystick);
  SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  SDL_TLSCleanup();  // SDL's thread-local data (its error buffer) of a thread it did not create
}

}  // namespace vap::teleop
