// The teleop configuration file: the control loop (rate, safety limits and
// watchdogs, manual speeds) and the autonomous controllers' gains, read into
// the config structs of control_loop.hpp and controllers.hpp. Their in-code
// defaults are the only ones: resources/teleop/teleop.yaml, the shipped file,
// equals TeleopConfig{} (tests/teleop/teleop_config_test.cpp checks it).
//
// File format (every key except `format` is optional: a missing key keeps the
// struct's default; keys are the C++ field names; unknown keys are errors):
//
//   format: vap-teleop/1              # first key
//   control_loop:                     # ControlLoopConfig
//     rate_hz: 50
//     safety: {v_lim_mps: 0.4, ...}   # SafetyConfig, every field
//     manual_speeds: {arm_xy_mps: 0.1, ...}   # ManualSpeeds (ControlLoopConfig::speeds)
//   arm_controller:                   # ArmControllerConfig
//     x: {threshold: 0.05, outer: 5.0, inner: 5.0}   # GainRegions; also y, z, roll
//     v_lim: 0.4
//     ...
//   base_controller:                  # BaseControllerConfig
//     forward: {threshold: 0.05, outer: 25.0, inner: 25.0}   # also lateral
//     rotation_gain: 8.594366926962348
//     ...
//
// Numbers and booleans are unquoted scalars; SI units, angles in radians.
#pragma once

#include <cstddef>
#include <string>

#include "teleop/control_loop.hpp"
#include "teleop/controllers.hpp"

namespace vap::teleop {

struct TeleopConfig {
  ControlLoopConfig loop;
  ArmControllerConfig arm;
  BaseControllerConfig base;

  // Validates each part with its own validate(); throws std::invalid_argument
  // whose message starts with the key path in the file, e.g.
  // "control_loop.safety.v_lim_mps: must be finite and >= 0".
  void validate() const;
};

// The largest teleop configuration file accepted (1 MiB).
constexpr std::size_t kMaxTeleopConfigFileBytes = 1u << 20;

// Parses a teleop configuration file's text. `source_name` is used in messages
// only. Throws std::invalid_argument "SOURCE:LINE:COL: error: KEY.PATH: what"
// (line and column 1-based, pointing at the offending key for unknown and
// duplicate keys, at its value for wrong types and out-of-range values; at
// the enclosing mapping when the value at fault is a default not in the file,
// e.g. hold_m left at its default above a tolerance_m set in the file; 1:1
// for whole-file problems) for anything that is not a valid vap-teleop/1 file:
// invalid YAML, not a mapping, a missing or wrong `format`, unknown or
// duplicate keys, wrong types, values that TeleopConfig::validate rejects, a
// second YAML document, text over kMaxTeleopConfigFileBytes. Never throws
// anything else (except std::bad_alloc).
TeleopConfig parse_teleop_config(const std::string& yaml_text, const std::string& source_name);

// Reads `path` and parses it as above (SOURCE = path). An unreadable file or
// one over kMaxTeleopConfigFileBytes is a std::invalid_argument "PATH:1:1: error: ...".
TeleopConfig load_teleop_config(const std::string& path);

}  // namespace vap::teleop
