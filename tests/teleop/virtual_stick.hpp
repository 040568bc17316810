// A virtual SDL joystick driven by a test or benchmark (SDL's own virtual
// joystick API, so the real SDL code path runs), and a bounded wait. The
// caller's thread must hold SDL_InitSubSystem(SDL_INIT_JOYSTICK).
#pragma once

#include <SDL.h>

#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

#include "teleop/command.hpp"

namespace vap::teleop::test_support {

// Polls `done` until it holds or `limit` passes; never asserts a timing.
inline bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds limit = std::chrono::milliseconds(2000)) {
  const auto deadline = Clock::now() + limit;
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

// One virtual device, opened by the test so that it can be driven.
class VirtualStick {
 public:
  VirtualStick(const char* name, Uint16 vendor, Uint16 product, int axes = 4, int buttons = 8) {
    SDL_VirtualJoystickDesc desc;
    SDL_zero(desc);
    desc.version = SDL_VIRTUAL_JOYSTICK_DESC_VERSION;
    desc.type = SDL_JOYSTICK_TYPE_FLIGHT_STICK;
    desc.naxes = static_cast<Uint16>(axes);
    desc.nbuttons = static_cast<Uint16>(buttons);
    desc.vendor_id = vendor;
    desc.product_id = product;
    desc.name = name;
    const int index = SDL_JoystickAttachVirtualEx(&desc);
    if (index < 0) throw std::runtime_error(std::string("SDL_JoystickAttachVirtualEx: ") + SDL_GetError());
    guid_ = SDL_JoystickGetDeviceGUID(index);
    joystick_ = SDL_JoystickOpen(index);
    if (joystick_ == nullptr) throw std::runtime_error(std::string("SDL_JoystickOpen: ") + SDL_GetError());
    instance_ = SDL_JoystickInstanceID(joystick_);
  }
  ~VirtualStick() { detach(); }
  VirtualStick(const VirtualStick&) = delete;
  VirtualStick& operator=(const VirtualStick&) = delete;

  void axis(int axis, Sint16 value) {
    if (SDL_JoystickSetVirtualAxis(joystick_, axis, value) != 0) {
      throw std::runtime_error(std::string("SDL_JoystickSetVirtualAxis: ") + SDL_GetError());
    }
  }
  void button(int button, bool pressed) {
    if (SDL_JoystickSetVirtualButton(joystick_, button, pressed ? 1 : 0) != 0) {
      throw std::runtime_error(std::string("SDL_JoystickSetVirtualButton: ") + SDL_GetError());
    }
  }
  std::string guid() const {
    char text[33] = {};
    SDL_JoystickGetGUIDString(guid_, text, sizeof text);
    return text;
  }
  void detach() {
    if (joystick_ == nullptr) return;
    SDL_JoystickClose(joystick_);
    joystick_ = nullptr;
    // Device indices shift as devices come and go: find ours by instance id.
    for (int i = 0; i < SDL_NumJoysticks(); ++i) {
      if (SDL_JoystickGetDeviceInstanceID(i) == instance_) {
        SDL_JoystickDetachVirtual(i);
        return;
      }
    }
  }

 private:
  SDL_Joystick* joystick_ = nullptr;
  SDL_JoystickID instance_ = -1;
  SDL_JoystickGUID guid_{};
};

}  // namespace vap::teleop::test_support
