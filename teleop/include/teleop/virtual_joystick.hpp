// A virtual SDL joystick (SDL's own virtual joystick API,
// SDL_JoystickAttachVirtualEx), so that the real SDL code path of the
// joystick service runs without hardware: the tests and benchmarks drive one,
// and vap-study's ROS mode gives the simulated operator one (the station's
// JoystickService opens it as it would a USB stick). The caller's thread must
// hold SDL_InitSubSystem(SDL_INIT_JOYSTICK) for the device's lifetime;
// axis() and button() may be called from any thread (SDL locks its joystick
// API) and take effect at the service's next SDL_JoystickUpdate.
#pragma once

#include <SDL.h>

#include <string>

namespace vap::teleop {

class VirtualJoystick {
 public:
  // Attaches a flight stick with `axes` axes and `buttons` buttons and opens
  // it. Throws std::runtime_error with SDL's message when SDL refuses.
  VirtualJoystick(const char* name, Uint16 vendor, Uint16 product, int axes = 4, int buttons = 8);
  ~VirtualJoystick() { detach(); }
  VirtualJoystick(const VirtualJoystick&) = delete;
  VirtualJoystick& operator=(const VirtualJoystick&) = delete;

  // Throw std::runtime_error with SDL's message (e.g. an index it lacks).
  void axis(int axis, Sint16 value);
  void button(int button, bool pressed);
  std::string guid() const;
  // Closes and detaches the device (hot-unplug); the destructor does it too.
  void detach();

 private:
  SDL_Joystick* joystick_ = nullptr;
  SDL_JoystickID instance_ = -1;
  SDL_JoystickGUID guid_{};
};

}  // namespace vap::teleop
