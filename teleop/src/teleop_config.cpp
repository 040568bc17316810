#include "teleop/teleop_config.hpp"

#include <yaml-cpp/yaml.h>

#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "yaml_reader.hpp"

namespace vap::teleop {

namespace {

constexpr yaml::FileRules kRules{"vap-teleop/1", "teleop", kMaxTeleopConfigFileBytes};

// One key of a section: the C++ field it sets, exactly one of the three.
template <class S>
struct Field {
  const char* key;
  double S::*number = nullptr;
  bool S::*flag = nullptr;
  GainRegions S::*regions = nullptr;
};

template <class S>
Field<S> number(const char* key, double S::*member) {
  return {key, member, nullptr, nullptr};
}
template <class S>
Field<S> flag(const char* key, bool S::*member) {
  return {key, nullptr, member, nullptr};
}
template <class S>
Field<S> regions(const char* key, GainRegions S::*member) {
  return {key, nullptr, nullptr, member};
}

// Every field of every struct, by its C++ name (the file's key).
const std::vector<Field<GainRegions>>& region_fields() {
  static const std::vector<Field<GainRegions>> table = {
      number("threshold", &GainRegions::threshold),
      number("outer", &GainRegions::outer),
      number("inner", &GainRegions::inner),
  };
  return table;
}

const std::vector<Field<SafetyConfig>>& safety_fields() {
  using S = SafetyConfig;
  static const std::vector<Field<S>> table = {
      number("v_lim_mps", &S::v_lim_mps),
      number("w_lim_radps", &S::w_lim_radps),
      number("joystick_max_age_s", &S::joystick_max_age_s),
      flag("require_deadman", &S::require_deadman),
      flag("joystick_required_for_autonomy", &S::joystick_required_for_autonomy),
      number("centre_tolerance", &S::centre_tolerance),
  };
  return table;
}

const std::vector<Field<ManualSpeeds>>& speed_fields() {
  using S = ManualSpeeds;
  static const std::vector<Field<S>> table = {
      number("arm_xy_mps", &S::arm_xy_mps),
      number("arm_z_mps", &S::arm_z_mps),
      number("arm_roll_radps", &S::arm_roll_radps),
      number("arm_pitch_radps", &S::arm_pitch_radps),
      number("base_xy_mps", &S::base_xy_mps),
      number("base_rotation_radps", &S::base_rotation_radps),
      number("yaw_select_radps", &S::yaw_select_radps),
  };
  return table;
}

const std::vector<Field<ArmControllerConfig>>& arm_fields() {
  using S = ArmControllerConfig;
  static const std::vector<Field<S>> table = {
      regions("x", &S::x),
      regions("y", &S::y),
      regions("z", &S::z),
      regions("roll", &S::roll),
      number("v_lim", &S::v_lim),
      number("w_lim", &S::w_lim),
      number("tolerance_m", &S::tolerance_m),
      number("tolerance_rad", &S::tolerance_rad),
      number("hold_m", &S::hold_m),
      number("hold_rad", &S::hold_rad),
  };
  return table;
}

const std::vector<Field<BaseControllerConfig>>& base_fields() {
  using S = BaseControllerConfig;
  static const std::vector<Field<S>> table = {
      regions("forward", &S::forward),
      regions("lateral", &S::lateral),
      number("lateral_far_distance_m", &S::lateral_far_distance_m),
      number("lateral_far_factor", &S::lateral_far_factor),
      number("lateral_near_factor", &S::lateral_near_factor),
      number("lateral_close_distance_m", &S::lateral_close_distance_m),
      number("lateral_close_factor", &S::lateral_close_factor),
      number("rotation_gain", &S::rotation_gain),
      number("rotate_within_m", &S::rotate_within_m),
      number("v_lim", &S::v_lim),
      number("w_lim", &S::w_lim),
      number("tolerance_m", &S::tolerance_m),
      number("tolerance_rad", &S::tolerance_rad),
      number("hold_m", &S::hold_m),
      number("hold_rad", &S::hold_rad),
  };
  return table;
}

template <class S>
std::vector<std::string> keys_of(const std::vector<Field<S>>& table) {
  std::vector<std::string> keys;
  for (const Field<S>& f : table) keys.emplace_back(f.key);
  return keys;
}

// Rewrites a struct's validate() message "Owner.key: what" to "file.path.key: what".
[[noreturn]] void rethrow_as(const std::invalid_argument& error,
                             const std::vector<std::pair<std::string, std::string>>& owners,
                             const std::string& section) {
  const std::string message = error.what();
  for (const auto& [owner, path] : owners) {
    const std::string prefix = owner + ".";
    if (message.rfind(prefix, 0) == 0) throw std::invalid_argument(path + "." + message.substr(prefix.size()));
  }
  throw std::invalid_argument(section + ": " + message);
}

// Walks one vap-teleop/1 document. Remembers where each key path was read
// (the value's mark; a section's mapping) so that validate()'s verdict,
// which knows only the key, can point into the file.
class Parser {
 public:
  explicit Parser(const yaml::Reader& reader) : r_(reader) {}

  TeleopConfig parse(const YAML::Node& root) {
    const yaml::Entries top =
        r_.top_level(root, kRules, {"format", "control_loop", "arm_controller", "base_controller"});
    sites_[""] = root.Mark();
    TeleopConfig c;
    for (const yaml::Entry& e : top) {
      if (e.name == "control_loop") control_loop(e.value, c.loop);
      if (e.name == "arm_controller") section(e.value, e.name, arm_fields(), c.arm);
      if (e.name == "base_controller") section(e.value, e.name, base_fields(), c.base);
    }
    try {
      c.validate();
    } catch (const std::invalid_argument& error) {
      const std::string message = error.what();  // "key.path: what"
      const std::size_t colon = message.find(": ");
      if (colon == std::string::npos) r_.fail(root.Mark(), "", message);
      const std::string path = message.substr(0, colon);
      r_.fail(site_of(path), path, message.substr(colon + 2));
    }
    return c;
  }

 private:
  void control_loop(const YAML::Node& node, ControlLoopConfig& out) {
    const std::string path = "control_loop";
    sites_[path] = node.Mark();
    for (const yaml::Entry& e : r_.map_entries(node, path, {"rate_hz", "safety", "manual_speeds"})) {
      const std::string key = yaml::join(path, e.name);
      if (e.name == "rate_hz") {
        sites_[key] = e.value.Mark();
        out.rate_hz = r_.number(e.value, key);
      }
      if (e.name == "safety") section(e.value, key, safety_fields(), out.safety);
      if (e.name == "manual_speeds") section(e.value, key, speed_fields(), out.speeds);
    }
  }

  template <class S>
  void section(const YAML::Node& node, const std::string& path, const std::vector<Field<S>>& table, S& out) {
    sites_[path] = node.Mark();
    for (const yaml::Entry& e : r_.map_entries(node, path, keys_of(table))) {
      const std::string key = yaml::join(path, e.name);
      for (const Field<S>& f : table) {
        if (e.name != f.key) continue;
        if (f.regions != nullptr) {
          section(e.value, key, region_fields(), out.*f.regions);
          continue;
        }
        sites_[key] = e.value.Mark();
        if (f.number != nullptr) out.*f.number = r_.number(e.value, key);
        if (f.flag != nullptr) out.*f.flag = r_.boolean(e.value, key);
      }
    }
  }

  // Where `path` was read, else where its nearest enclosing section was.
  YAML::Mark site_of(std::string path) const {
    for (;;) {
      const auto it = sites_.find(path);
      if (it != sites_.end()) return it->second;
      const std::size_t dot = path.rfind('.');
      path = dot == std::string::npos ? "" : path.substr(0, dot);
    }
  }

  const yaml::Reader& r_;
  std::map<std::string, YAML::Mark> sites_;
};

}  // namespace

void TeleopConfig::validate() const {
  try {
    loop.validate();
  } catch (const std::invalid_argument& e) {
    rethrow_as(e,
               {{"ControlLoopConfig", "control_loop"},
                {"SafetyConfig", "control_loop.safety"},
                {"ManualSpeeds", "control_loop.manual_speeds"}},
               "control_loop");
  }
  try {
    arm.validate();
  } catch (const std::invalid_argument& e) {
    rethrow_as(e, {{"ArmControllerConfig", "arm_controller"}}, "arm_controller");
  }
  try {
    base.validate();
  } catch (const std::invalid_argument& e) {
    rethrow_as(e, {{"BaseControllerConfig", "base_controller"}}, "base_controller");
  }
}

TeleopConfig parse_teleop_config(const std::string& yaml_text, const std::string& source_name) {
  const yaml::Reader reader(source_name);
  return reader.parse_document(yaml_text, kRules, [&](const YAML::Node& root) { return Parser(reader).parse(root); });
}

TeleopConfig load_teleop_config(const std::string& path) {
  const yaml::Reader reader(path);
  return parse_teleop_config(reader.read_file(kRules), path);
}

}  // namespace vap::teleop
