// The joystick mapping: which device to open, which of its axes and buttons
// drive teleop, and how each axis is shaped. Loaded
// from a YAML file (resources/teleop/joystick.yaml is the shipped default and
// equals JoystickMapping{}: the defaults below are the only ones).
//
// File format (every key except `device`, `deadman` and the axis shaping keys
// is required; unknown keys are errors):
//
//   format: vap-joystick/1        # first key
//   device:                       # optional (default: index 0); exactly one of
//     index: 0                    #   SDL device index among those present
//     # name: "Extreme 3D"        #   substring of the device name, case-insensitive
//     # guid: 030000006d04000015c2000000000000   # SDL GUID string, 32 hex digits
//   axes:                         # x, y, twist, each:
//     x: {index: 0, deadzone: 0.1, scale: 1.0, invert: false, expo: 0.0}
//     y: {index: 1, invert: true}     # shaping keys default to AxisShaping{}
//     twist: {index: 2}
//   buttons:                      # SDL button indices, all different
//     trigger: 0
//     mode_cycle: 1
//     gripper_toggle: 2
//     estop: 3
//     deadman: 4                  # optional; absent or null = no dead-man button
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <variant>

#include "teleop/axis.hpp"

namespace vap::teleop {

// Device selectors: exactly one is in force (the variant holds one).
struct DeviceByIndex {
  int index = 0;  // SDL device index, >= 0
  bool operator==(const DeviceByIndex& o) const { return index == o.index; }
};
struct DeviceByName {
  std::string substring;  // non-empty; matched case-insensitively (ASCII) against SDL's device name
  bool operator==(const DeviceByName& o) const { return substring == o.substring; }
};
struct DeviceByGuid {
  std::string guid;  // 32 hex digits as SDL_JoystickGetGUIDString writes them; compared case-insensitively
  bool operator==(const DeviceByGuid& o) const { return guid == o.guid; }
};
using DeviceSelector = std::variant<DeviceByIndex, DeviceByName, DeviceByGuid>;

struct AxisMapping {
  int index = 0;  // SDL axis index, >= 0
  AxisShaping shaping;
  bool operator==(const AxisMapping& o) const { return index == o.index && shaping == o.shaping; }
  bool operator!=(const AxisMapping& o) const { return !(*this == o); }
};

struct ButtonMapping {
  int trigger = 0;               // confirm a manual subtask
  int mode_cycle = 1;            // next control mode
  int gripper_toggle = 2;        // open/close the gripper
  int estop = 3;                 // latch the e-stop
  std::optional<int> deadman{};  // when set, motion only while it is held
  bool operator==(const ButtonMapping& o) const {
    return trigger == o.trigger && mode_cycle == o.mode_cycle && gripper_toggle == o.gripper_toggle &&
           estop == o.estop && deadman == o.deadman;
  }
};

// Defaults: a flight stick (Logitech Extreme 3D-like). Axis 1 reads negative
// when the stick is pushed away from the operator, so y is inverted to make
// +y "forward".
struct JoystickMapping {
  DeviceSelector device = DeviceByIndex{0};
  AxisMapping x{0, AxisShaping{}};
  AxisMapping y{1, AxisShaping{0.1, 1.0, true, 0.0}};
  AxisMapping twist{2, AxisShaping{0.15, 1.0, false, 0.0}};
  ButtonMapping buttons{};

  // Throws std::invalid_argument whose message starts with the key path, e.g.
  // "axes.x.deadzone: must be in [0, 1), got 1.5", for a negative index, an
  // empty name, a malformed GUID, shaping out of range (AxisShaping::validate),
  // or two roles on the same axis or button index.
  void validate() const;

  bool operator==(const JoystickMapping& o) const {
    return device == o.device && x == o.x && y == o.y && twist == o.twist && buttons == o.buttons;
  }
  bool operator!=(const JoystickMapping& o) const { return !(*this == o); }
};

// The largest mapping file accepted (1 MiB).
constexpr std::size_t kMaxMappingFileBytes = 1u << 20;

// Parses a mapping file's text. `source_name` is used in messages only.
// Throws std::invalid_argument "SOURCE:LINE:COL: error: KEY.PATH: what" (line
// and column 1-based, pointing at the offending key or value; the parent
// mapping for a missing key; 1:1 for whole-file problems) for anything that is
// not a valid vap-joystick/1 file: invalid YAML, not a mapping, a missing or
// wrong `format`, unknown or duplicate keys, missing axes or buttons, wrong
// types, out-of-range values, two device selectors, indices reused, text over
// kMaxMappingFileBytes. Never throws anything else (except std::bad_alloc).
JoystickMapping parse_mapping(const std::string& yaml_text, const std::string& source_name);

// Reads `path` and parses it as above (SOURCE = path). An unreadable file or
// one over kMaxMappingFileBytes is a std::invalid_argument "PATH:1:1: error: ...".
JoystickMapping load_mapping(const std::string& path);

}  // namespace vap::teleop
