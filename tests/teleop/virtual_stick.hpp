// A virtual SDL joystick driven by a test or benchmark (teleop's
// VirtualJoystick: SDL's own virtual joystick API, so the real SDL code path
// runs), and a bounded wait. The
// caller's thread must hold SDL_InitSubSystem(SDL_INIT_JOYSTICK).
#pragma once

#include <SDL.h>

#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

#include "teleop/command.hpp"
#include "teleop/virtual_joystick.hpp"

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
using VirtualStick = VirtualJoystick;

}  // namespace vap::teleop::test_support
