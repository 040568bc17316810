#include "teleop/mapping.hpp"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <fstream>
#include <initializer_list>
#include <locale>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace vap::teleop {

namespace {

constexpr const char* kFormat = "vap-joystick/1";
constexpr int kMaxIndex = 1023;  // SDL reports far fewer axes/buttons; larger is a typo

bool is_guid(const std::string& s) {
  if (s.size() != 32) return false;
  for (char c : s) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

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

const char* kind_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Scalar:
      return "a scalar";
    case YAML::NodeType::Null:
      return "null";
    default:
      return "nothing";
  }
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s.substr(0, 60)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (s.size() > 60) out += "...";
  return out + "'";
}

// Walks one YAML document; each helper checks one node's shape and throws an
// invalid_argument pointing at it.
class Parser {
 public:
  explicit Parser(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& path, const std::string& what) const {
    const int line = mark.line < 0 ? 1 : mark.line + 1;  // yaml-cpp counts from 0, -1 when unknown
    const int column = mark.column < 0 ? 1 : mark.column + 1;
    throw std::invalid_argument(source_ + ":" + std::to_string(line) + ":" + std::to_string(column) +
                                ": error: " + (path.empty() ? "(file)" : path) + ": " + what);
  }

  JoystickMapping parse(const YAML::Node& root) {
    if (!root.IsMap()) fail(root.Mark(), "", std::string("must be a mapping, got ") + kind_name(root));
    const Entries top = entries(root, "", {"format", "device", "axes", "buttons"});
    const Entry* format = find(top, "format");
    if (format == nullptr)
      fail(root.Mark(), "format", std::string("missing: the file starts with `format: ") + kFormat + "`");
    if (format != &top.front()) fail(format->key.Mark(), "format", "must be the first key");
    const std::string name = string(format->value, "format");
    if (name != kFormat) fail(format->value.Mark(), "format", "unsupported " + quoted(name) + ", expected " + kFormat);

    JoystickMapping m;
    if (const Entry* device = find(top, "device")) m.device = selector(device->value, "device");

    const Entry* axes = required(top, root, "", "axes");
    const YAML::Node& axes_node = axes->value;
    const Entries axis_entries = map_entries(axes_node, "axes", {"x", "y", "twist"});
    m.x = axis(required(axis_entries, axes_node, "axes", "x")->value, "axes.x");
    m.y = axis(required(axis_entries, axes_node, "axes", "y")->value, "axes.y");
    m.twist = axis(required(axis_entries, axes_node, "axes", "twist")->value, "axes.twist");
    const std::vector<Role> axes_used = axis_roles(m);
    const YAML::Node axis_nodes[] = {find(axis_entries, "x")->value, find(axis_entries, "y")->value,
                                     find(axis_entries, "twist")->value};
    for (std::size_t i = 0; i < axes_used.size(); ++i) {
      const std::string why = reused(axes_used, i, "axis");
      if (!why.empty()) fail(axis_nodes[i]["index"].Mark(), axes_used[i].path, why);
    }

    const Entry* buttons = required(top, root, "", "buttons");
    const YAML::Node& buttons_node = buttons->value;
    const Entries button_entries =
        map_entries(buttons_node, "buttons", {"trigger", "mode_cycle", "gripper_toggle", "estop", "deadman"});
    auto button = [&](const char* key) {
      const Entry* e = required(button_entries, buttons_node, "buttons", key);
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
        fail(find(button_entries, key)->value.Mark(), buttons_used[i].path, why);
      }
    }

    // Every check above has a location; this one guards against the two drifting apart.
    try {
      m.validate();
    } catch (const std::invalid_argument& e) {
      fail(root.Mark(), "", e.what());
    }
    return m;
  }

 private:
  struct Entry {
    std::string name;
    YAML::Node key;
    YAML::Node value;
  };
  using Entries = std::vector<Entry>;

  static const Entry* find(const Entries& entries, const std::string& name) {
    for (const Entry& e : entries) {
      if (e.name == name) return &e;
    }
    return nullptr;
  }

  const Entry* required(const Entries& entries, const YAML::Node& parent, const std::string& path,
                        const char* name) const {
    const Entry* e = find(entries, name);
    if (e == nullptr) fail(parent.Mark(), join(path, name), "missing");
    return e;
  }

  Entries map_entries(const YAML::Node& node, const std::string& path,
                      std::initializer_list<const char*> allowed) const {
    if (!node.IsMap()) fail(node.Mark(), path, std::string("must be a mapping, got ") + kind_name(node));
    return entries(node, path, allowed);
  }

  // The entries of a mapping, in file order; keys must be plain strings from `allowed`, each once.
  Entries entries(const YAML::Node& node, const std::string& path, std::initializer_list<const char*> allowed) const {
    Entries out;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const YAML::Node key = it->first;
      if (!key.IsScalar()) fail(key.Mark(), path, std::string("a key must be a string, got ") + kind_name(key));
      const std::string name = key.Scalar();
      bool known = false;
      for (const char* a : allowed) known = known || name == a;
      if (!known) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(key.Mark(), join(path, name), "unknown key (expected one of: " + list + ")");
      }
      if (find(out, name) != nullptr) fail(key.Mark(), join(path, name), "duplicate key");
      out.push_back({name, key, it->second});
    }
    return out;
  }

  // A plain (unquoted) scalar, for numbers and booleans.
  std::string plain(const YAML::Node& node, const std::string& path, const char* what) const {
    if (!node.IsScalar() || node.Tag() != "?")
      fail(node.Mark(), path,
           std::string("must be ") + what + ", got " + (node.IsScalar() ? "a quoted string" : kind_name(node)));
    return node.Scalar();
  }

  std::string string(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) fail(node.Mark(), path, std::string("must be a string, got ") + kind_name(node));
    return node.Scalar();
  }

  int index(const YAML::Node& node, const std::string& path) const {
    const std::string text = plain(node, path, "an integer");
    std::size_t i = (!text.empty() && (text[0] == '-' || text[0] == '+')) ? 1 : 0;
    const bool digits =
        i < text.size() && text.size() - i <= 9 && text.find_first_not_of("0123456789", i) == std::string::npos;
    if (!digits) fail(node.Mark(), path, "must be an integer, got " + quoted(text));
    const int value = std::stoi(text);  // at most 9 digits: fits
    const std::string why = index_error(value);
    if (!why.empty()) fail(node.Mark(), path, why);
    return value;
  }

  double number(const YAML::Node& node, const std::string& path) const {
    const std::string text = plain(node, path, "a number");
    std::istringstream in(text);
    in.imbue(std::locale::classic());
    double value = 0.0;
    in >> value;
    if (in.fail() || !(in >> std::ws).eof()) fail(node.Mark(), path, "must be a number, got " + quoted(text));
    return value;
  }

  bool boolean(const YAML::Node& node, const std::string& path) const {
    const std::string text = plain(node, path, "true or false");
    if (text == "true" || text == "True" || text == "TRUE") return true;
    if (text == "false" || text == "False" || text == "FALSE") return false;
    fail(node.Mark(), path, "must be true or false, got " + quoted(text));
  }

  DeviceSelector selector(const YAML::Node& node, const std::string& path) const {
    const Entries e = map_entries(node, path, {"index", "name", "guid"});
    if (e.empty()) fail(node.Mark(), path, "needs one of index, name, guid");
    if (e.size() > 1) fail(e[1].key.Mark(), join(path, e[1].name), "only one of index, name, guid may be given");
    const Entry& only = e.front();
    const std::string key = join(path, only.name);
    if (only.name == "index") return DeviceByIndex{index(only.value, key)};
    const std::string text = string(only.value, key);
    if (only.name == "name") {
      if (text.empty()) fail(only.value.Mark(), key, "must not be empty");
      return DeviceByName{text};
    }
    if (!is_guid(text)) fail(only.value.Mark(), key, "must be 32 hex digits, got " + quoted(text));
    return DeviceByGuid{text};
  }

  AxisMapping axis(const YAML::Node& node, const std::string& path) const {
    const Entries e = map_entries(node, path, {"index", "deadzone", "scale", "invert", "expo"});
    AxisMapping a;
    a.index = index(required(e, node, path, "index")->value, join(path, "index"));
    for (const Entry& entry : e) {
      AxisShaping probe;  // defaults elsewhere, so validate() speaks about this field only
      if (entry.name == "deadzone") a.shaping.deadzone = probe.deadzone = number(entry.value, join(path, entry.name));
      if (entry.name == "scale") a.shaping.scale = probe.scale = number(entry.value, join(path, entry.name));
      if (entry.name == "expo") a.shaping.expo = probe.expo = number(entry.value, join(path, entry.name));
      if (entry.name == "invert") a.shaping.invert = boolean(entry.value, join(path, entry.name));
      try {
        probe.validate();
      } catch (const std::invalid_argument& error) {
        const std::string message = error.what();  // "field: what"
        const std::size_t colon = message.find(": ");
        fail(entry.value.Mark(), path + "." + message.substr(0, colon), message.substr(colon + 2));
      }
    }
    return a;
  }

  const std::string& source_;
};

// Remembers where the newest document began; ignores everything else.
struct DocumentCounter : YAML::EventHandler {
  YAML::Mark last_start = YAML::Mark::null_mark();
  void OnDocumentStart(const YAML::Mark& mark) override { last_start = mark; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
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
  Parser parser(source_name);
  const YAML::Mark start = YAML::Mark::null_mark();  // reads "1:1"
  if (yaml_text.size() > kMaxMappingFileBytes) {
    parser.fail(start, "",
                "file is " + std::to_string(yaml_text.size()) + " bytes, over the limit of " +
                    std::to_string(kMaxMappingFileBytes) + " (1 MiB)");
  }
  // Count the documents with the event parser first: yaml-cpp 0.7's LoadAll
  // never returns on some inputs (a stray ',' at block level yields endless
  // empty documents; found by MappingFuzz), so at most two are asked for.
  YAML::Node root;
  try {
    std::istringstream in(yaml_text);
    YAML::Parser events(in);
    DocumentCounter counter;
    if (!events.HandleNextDocument(counter)) {
      parser.fail(start, "", "empty: expected a mapping starting with `format: vap-joystick/1`");
    }
    if (events.HandleNextDocument(counter)) {
      parser.fail(counter.last_start, "", "a second YAML document (a mapping file holds one)");
    }
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    parser.fail(e.mark, "", "invalid YAML: " + e.msg);
  }
  try {
    return parser.parse(root);
  } catch (const YAML::Exception& e) {
    // yaml-cpp may still throw on odd nodes.
    parser.fail(e.mark, "", e.msg);
  }
}

JoystickMapping load_mapping(const std::string& path) {
  Parser parser(path);
  const YAML::Mark start = YAML::Mark::null_mark();
  std::ifstream in(path, std::ios::binary);
  if (!in) parser.fail(start, "", "cannot open the file");
  std::string text;
  char buffer[65536];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxMappingFileBytes) {
      parser.fail(start, "", "file is over the limit of " + std::to_string(kMaxMappingFileBytes) + " bytes (1 MiB)");
    }
  }
  if (in.bad()) parser.fail(start, "", "cannot read the file");
  return parse_mapping(text, path);
}

}  // namespace vap::teleop
