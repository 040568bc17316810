#include "teleop/mapping.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <stdexcept>
#include <utility>
#include <vector>

#include "yaml_reader.hpp"

namespace vap::teleop {

namespace {

using yaml::find;
using yaml::join;
using yaml::quoted;

constexpr yaml::FileRules kRules{"vap-joystick/1", "mapping", kMaxMappingFileBytes};
constexpr int kMaxIndex = 1023;  // SDL reports far fewer axes/buttons; larger is a typo

bool is_guid(const std::string& s) {
  if (s.size() != 32) return false;
  for (char c : s) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// Each role that holds an index, for the duplicate checks.
struct Role {
  std::string path;
  int index;
};

std::vector<Role> axis_roles(const JoystickMapping& m) {
  return {{"axes.x.index", m.x.index}, {"axes.y.index", m.y.index}, {"axes.twist.index", m.twist.index}};
}

std::vector<Role> button_roles(const JoystickMapping& m) {
  std::vector<Role> roles = {{"buttons.trigger", m.buttons.trigger},
                             {"buttons.mode_cycle", m.buttons.mode_cycle},
                             {"buttons.gripper_toggle", m.buttons.gripper_toggle},
                             {"buttons.estop", m.buttons.estop}};
  if (m.buttons.deadman) roles.push_back({"buttons.deadman", *m.buttons.deadman});
  return roles;
}

// "" when fine, else "what" for the role at `i` (an earlier role holds its index).
std::string reused(const std::vector<Role>& roles, std::size_t i, const char* kind) {
  for (std::size_t j = 0; j < i; ++j) {
    if (roles[j].index == roles[i].index) {
      return std::string(kind) + " " + std::to_string(roles[i].index) + " is already used by " + roles[j].path;
    }
  }
  return "";
}

std::string index_error(int index) {
  if (index < 0 || index > kMaxIndex) {
    return "must be an integer in [0, " + std::to_string(kMaxIndex) + "], got " + std::to_string(index);
  }
  return "";
}

// Walks one YAML document; each helper checks one node's shape and throws an
// invalid_argument pointing at it.
class Parser {
 public:
  explicit Parser(const yaml::Reader& reader) : r_(reader) {}

  JoystickMapping parse(const YAML::Node& root) {
    const Entries top = r_.top_level(root, kRules, {"format", "device", "axes", "buttons"});

    JoystickMapping m;
    if (const Entry* device = find(top, "device")) m.device = selector(device->value, "device");

    const Entry* axes = r_.required(top, root, "", "axes");
    const YAML::Node& axes_node = axes->value;
    const Entries axis_entries = r_.map_entries(axes_node, "axes", {"x", "y", "twist"});
    m.x = axis(r_.required(axis_entries, axes_node, "axes", "x")->value, "axes.x");
    m.y = axis(r_.required(axis_entries, axes_node, "axes", "y")->value, "axes.y");
    m.twist = axis(r_.required(axis_entries, axes_node, "axes", "twist")->value, "axes.twist");
    const std::vector<Role> axes_used = axis_roles(m);
    const YAML::Node axis_nodes[] = {find(axis_entries, "x")->value, find(axis_entries, "y")->value,
                                     find(axis_entries, "twist")->value};
    for (std::size_t i = 0; i < axes_used.size(); ++i) {
      const std::string why = reused(axes_used, i, "axis");
      if (!why.empty()) r_.fail(axis_nodes[i]["index"].Mark(), axes_used[i].path, why);
    }

    const Entry* buttons = r_.required(top, root, "", "buttons");
    const YAML::Node& buttons_node = buttons->value;
    const Entries button_entries =
        r_.map_entries(buttons_node, "buttons", {"trigger", "mode_cycle", "gripper_toggle", "estop", "deadman"});
    auto button = [&](const char* key) {
      const Entry* e = r_.required(button_entries, buttons_node, "buttons", key);
      return index(e->value, join("buttons", key));
    };
    m.buttons.trigger = button("trigger");
    m.buttons.mode_cycle = button("mode_cycle");
    m.buttons.gripper_toggle = button("gripper_toggle");
    m.buttons.estop = button("estop");
    const Entry* deadman = find(button_entries, "deadman");
    if (deadman != nullptr && !deadman->value.IsNull()) m.buttons.deadman = index(deadman->value, "buttons.deadman");
    const std::vector<Role> buttons_used = button_roles(m);
    for (std::size_t i = 0; i < buttons_used.size(); ++i) {
      const std::string why = reused(buttons_used, i, "button");
      if (!why.empty()) {
        const std::string key = buttons_used[i].path.substr(std::string("buttons.").size());
        r_.fail(find(button_entries, key)->value.Mark(), buttons_used[i].path, why);
      }
    }

    // Every check above has a location; this one guards against the two drifting apart.
    try {
      m.validate();
    } catch (const std::invalid_argument& e) {
      r_.fail(root.Mark(), "", e.what());
    }
    return m;
  }

 private:
  using Entry = yaml::Entry;
  using Entries = yaml::Entries;

  // An SDL index: an integer in [0, kMaxIndex].
  int index(const YAML::Node& node, const std::string& path) const {
    const int value = r_.integer(node, path);
    const std::string why = index_error(value);
    if (!why.empty()) r_.fail(node.Mark(), path, why);
    return value;
  }

  DeviceSelector selector(const YAML::Node& node, const std::string& path) const {
    const Entries e = r_.map_entries(node, path, {"index", "name", "guid"});
    if (e.empty()) r_.fail(node.Mark(), path, "needs one of index, name, guid");
    if (e.size() > 1) r_.fail(e[1].key.Mark(), join(path, e[1].name), "only one of index, name, guid may be given");
    const Entry& only = e.front();
    const std::string key = join(path, only.name);
    if (only.name == "index") return DeviceByIndex{index(only.value, key)};
    const std::string text = r_.string(only.value, key);
    if (only.name == "name") {
      if (text.empty()) r_.fail(only.value.Mark(), key, "must not be empty");
      return DeviceByName{text};
    }
    if (!is_guid(text)) r_.fail(only.value.Mark(), key, "must be 32 hex digits, got " + quoted(text));
    return DeviceByGuid{text};
  }

  AxisMapping axis(const YAML::Node& node, const std::string& path) const {
    const Entries e = r_.map_entries(node, path, {"index", "deadzone", "scale", "invert", "expo"});
    AxisMapping a;
    a.index = index(r_.required(e, node, path, "index")->value, join(path, "index"));
    for (const Entry& entry : e) {
      AxisShaping probe;  // defaults elsewhere, so validate() speaks about this field only
      if (entry.name == "deadzone")
        a.shaping.deadzone = probe.deadzone = r_.number(entry.value, join(path, entry.name));
      if (entry.name == "scale") a.shaping.scale = probe.scale = r_.number(entry.value, join(path, entry.name));
      if (entry.name == "expo") a.shaping.expo = probe.expo = r_.number(entry.value, join(path, entry.name));
      if (entry.name == "invert") a.shaping.invert = r_.boolean(entry.value, join(path, entry.name));
      try {
        probe.validate();
      } catch (const std::invalid_argument& error) {
        const std::string message = error.what();  // "field: what"
        const std::size_t colon = message.find(": ");
        r_.fail(entry.value.Mark(), path + "." + message.substr(0, colon), message.substr(colon + 2));
      }
    }
    return a;
  }

  const yaml::Reader& r_;
};

}  // namespace

void JoystickMapping::validate() const {
  if (const auto* by_index = std::get_if<DeviceByIndex>(&device)) {
    const std::string why = index_error(by_index->index);
    if (!why.empty()) throw std::invalid_argument("device.index: " + why);
  } else if (const auto* by_name = std::get_if<DeviceByName>(&device)) {
    if (by_name->substring.empty()) throw std::invalid_argument("device.name: must not be empty");
  } else if (const auto* by_guid = std::get_if<DeviceByGuid>(&device)) {
    if (!is_guid(by_guid->guid)) throw std::invalid_argument("device.guid: must be 32 hex digits");
  }
  const std::pair<const char*, const AxisMapping*> axes[] = {{"axes.x", &x}, {"axes.y", &y}, {"axes.twist", &twist}};
  for (const auto& [path, axis] : axes) {
    try {
      axis->shaping.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(path) + "." + e.what());
    }
  }
  for (const std::vector<Role>& roles : {axis_roles(*this), button_roles(*this)}) {
    for (std::size_t i = 0; i < roles.size(); ++i) {
      const std::string range = index_error(roles[i].index);
      if (!range.empty()) throw std::invalid_argument(roles[i].path + ": " + range);
    }
  }
  const std::vector<Role> axis_used = axis_roles(*this);
  for (std::size_t i = 0; i < axis_used.size(); ++i) {
    const std::string why = reused(axis_used, i, "axis");
    if (!why.empty()) throw std::invalid_argument(axis_used[i].path + ": " + why);
  }
  const std::vector<Role> button_used = button_roles(*this);
  for (std::size_t i = 0; i < button_used.size(); ++i) {
    const std::string why = reused(button_used, i, "button");
    if (!why.empty()) throw std::invalid_argument(button_used[i].path + ": " + why);
  }
}

JoystickMapping parse_mapping(const std::string& yaml_text, const std::string& source_name) {
  const yaml::Reader reader(source_name);
  return reader.parse_document(yaml_text, kRules, [&](const YAML::Node& root) { return Parser(reader).parse(root); });
}

JoystickMapping load_mapping(const std::string& path) {
  const yaml::Reader reader(path);
  return parse_mapping(reader.read_file(kRules), path);
}

}  // namespace vap::teleop
