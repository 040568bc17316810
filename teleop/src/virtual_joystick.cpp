#include "teleop/virtual_joystick.hpp"

#include <stdexcept>

namespace vap::teleop {

VirtualJoystick::VirtualJoystick(const char* name, Uint16 vendor, Uint16 product, int axes, int buttons) {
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

void VirtualJoystick::axis(int axis, Sint16 value) {
  if (SDL_JoystickSetVirtualAxis(joystick_, axis, value) != 0) {
    throw std::runtime_error(std::string("SDL_JoystickSetVirtualAxis: ") + SDL_GetError());
  }
}

void VirtualJoystick::button(int button, bool pressed) {
  if (SDL_JoystickSetVirtualButton(joystick_, button, pressed ? 1 : 0) != 0) {
    throw std::runtime_error(std::string("SDL_JoystickSetVirtualButton: ") + SDL_GetError());
  }
}

std::string VirtualJoystick::guid() const {
  char text[33] = {};
  SDL_JoystickGetGUIDString(guid_, text, sizeof text);
  return text;
}

void VirtualJoystick::detach() {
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

}  // namespace vap::teleop
