// The joystick service: an RAII owner of SDL's
// joystick subsystem with its own event thread, hot-plug, and the newest
// shaped state plus every button press and release for the control loop.
//
// Threading. Every SDL call of the service is made on its own thread: it calls
// SDL_InitSubSystem(SDL_INIT_JOYSTICK) (which brings SDL's event subsystem
// with it), opens and closes devices, loops on SDL_WaitEventTimeout (10 ms,
// which pumps SDL and so runs SDL_JoystickUpdate), and calls
// SDL_QuitSubSystem before it ends. The constructor waits for the thread's
// initialisation and the destructor joins it. state(), take_events() and
// dropped_events() may be called from any thread.
//
// SDL is process-global, hence:
//  - at most one JoystickService may exist at a time (the SDL event queue is
//    shared, so a second one would steal the first one's events); a second
//    constructor throws std::logic_error;
//  - no other code may pump SDL events (SDL_PollEvent, SDL_PumpEvents,
//    SDL_JoystickUpdate) while a service runs: it would consume them;
//  - other threads may use the joystick API (SDL locks it internally), e.g. a
//    test attaching virtual joysticks after its own SDL_InitSubSystem (SDL
//    counts the subsystem's users);
//  - before initialising, the service sets the hints
//    SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS=1 (the station's windows are
//    Qt's, not SDL's) and SDL_HINT_NO_SIGNAL_HANDLERS=1 (SDL would otherwise
//    turn SIGINT/SIGTERM into SDL_QUIT events, taking them from the app).
//
// Devices. The service opens the first device the mapping's selector matches
// when it starts and, while none is open, whenever SDL reports a new device
// (SDL_JOYDEVICEADDED). When the open device disappears (SDL_JOYDEVICEREMOVED,
// or SDL_JoystickGetAttached turning false) the state is at once disconnected
// with all axes 0 and buttons released, and a release event is queued for
// every button that was held. Mapped axes or buttons the device does not have
// read 0 / released.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "teleop/command.hpp"
#include "teleop/joystick_state.hpp"
#include "teleop/mapping.hpp"

namespace vap::teleop {

class JoystickService : public JoystickInput {
 public:
  static constexpr std::size_t kEventQueueCapacity = 1024;

  // Validates the mapping (std::invalid_argument naming the key), starts the
  // thread and waits for SDL's initialisation: std::runtime_error with SDL's
  // message if SDL_InitSubSystem fails, std::logic_error if another
  // JoystickService exists, std::invalid_argument if event_capacity is 0.
  // When the constructor returns, the thread has already tried to open a
  // matching device present at that moment.
  explicit JoystickService(JoystickMapping mapping, std::size_t event_capacity = kEventQueueCapacity);
  // Stops and joins the thread, which closes the device and quits SDL's
  // joystick subsystem. Returns within about one loop period.
  ~JoystickService() override;

  JoystickService(const JoystickService&) = delete;
  JoystickService& operator=(const JoystickService&) = delete;

  // The newest state (a copy, thread-safe). A disconnection is applied at
  // once: no reader sees a lost device's axes or held buttons.
  JoystickState state() const override;
  // Every press and release since the last call, oldest first. The queue
  // holds event_capacity events; beyond that the oldest are dropped and
  // counted in dropped_events(). When the device is lost, a release event is
  // queued for every button that was held; a button already held when a
  // device connects is reported as a press.
  std::vector<ButtonEvent> take_events() override;
  std::uint64_t dropped_events() const;

  const JoystickMapping& mapping() const { return mapping_; }

 private:
  void run();

  const JoystickMapping mapping_;
  const std::size_t event_capacity_;
  mutable std::mutex mutex_;  // guards state_, events_, dropped_
  JoystickState state_;
  std::deque<ButtonEvent> events_;
  std::uint64_t dropped_ = 0;
  std::atomic<bool> stop_{false};

  // The thread's start-up report to the constructor.
  std::condition_variable started_cv_;
  bool started_ = false;
  std::string start_error_;

  std::thread thread_;
};

}  // namespace vap::teleop
