#include "study/protocol.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>
#include <type_traits>
#include <utility>

#include "planner/task_loader.hpp"

namespace vap::study {

namespace fs = std::filesystem;

const char* to_string(StudyPlanner planner) { return planner == StudyPlanner::Vap ? "vap" : "vap+"; }

int Protocol::validation_practice() const {
  return validation.practice > 0 ? validation.practice : calibration.estimate_from_trial;
}

namespace {

constexpr const char* kFormat = "vap-study/1";

// Reads one protocol file; every error names the file, the line and the key
// (dotted from the root, e.g. "calibration.trials_per_mode").
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& what) const {
    fail_at(node.IsDefined() ? node.Mark().line + 1 : 0, key, what);
  }
  [[noreturn]] void fail_at(int line, const std::string& key, const std::string& what) const {
    std::ostringstream os;
    os << file_ << ":" << std::max(line, 0) << ": " << key << ": " << what;
    throw ProtocolError(os.str());
  }

  // `node` (named `key`) must be a map holding only `allowed` keys.
  void mapping(const YAML::Node& node, const std::string& key, const std::set<std::string>& allowed) const {
    if (!node.IsMap()) fail(node, key, "expected a map");
    for (const auto& kv : node) {
      const std::string name = kv.first.Scalar();
      if (!allowed.count(name)) fail(kv.first, join(key, name), "unknown key");
    }
  }

  // The child `name` of `map`; fails naming `parent.name` when required and missing.
  YAML::Node child(const YAML::Node& map, const std::string& parent, const std::string& name, bool required) const {
    YAML::Node n = map[name];
    if (!n && required) fail(map, join(parent, name), "missing");
    return n;
  }

  std::string text(const YAML::Node& map, const std::string& parent, const std::string& name) const {
    const YAML::Node n = child(map, parent, name, true);
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, join(parent, name), "expected a non-empty string");
    return n.Scalar();
  }

  template <typename T>
  T number(const YAML::Node& map, const std::string& parent, const std::string& name, T fallback, T min, T max) const {
    const YAML::Node n = child(map, parent, name, false);
    if (!n) return fallback;
    T v{};
    try {
      if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "not a scalar");
      v = n.as<T>();
    } catch (const YAML::Exception&) {
      const char* kind = std::is_integral<T>::value ? "an integer" : "a number";
      fail(at(map, name, n), join(parent, name), std::string("expected ") + kind + ", got " + shown(n));
    }
    if (!(v >= min && v <= max)) {
      std::ostringstream os;
      os << "must be in [" << min << ", " << max << "], got " << n.Scalar();
      fail(n, join(parent, name), os.str());
    }
    return v;
  }

  bool boolean(const YAML::Node& map, const std::string& parent, const std::string& name, bool fallback) const {
    const YAML::Node n = child(map, parent, name, false);
    if (!n) return fallback;
    try {
      if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "not a scalar");
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(at(map, name, n), join(parent, name), "expected true or false, got " + shown(n));
    }
  }

  // Where a value's error points: the value, or for `key:` with no value
  // (whose mark is where the next line starts) the key.
  static YAML::Node at(const YAML::Node& map, const std::string& name, const YAML::Node& value) {
    if (!value.IsNull()) return value;
    for (const auto& kv : map)
      if (kv.first.Scalar() == name) return kv.first;
    return value;
  }

  // A value as an error message quotes it: a scalar in quotes, else its kind
  // (`key:` with nothing after it is a null, not an empty string).
  static std::string shown(const YAML::Node& n) {
    if (n.IsScalar()) return "'" + n.Scalar() + "'";
    return n.IsSequence() ? "a list" : n.IsMap() ? "a map" : "no value";
  }

  static std::string join(const std::string& parent, const std::string& name) {
    return parent.empty() ? name : parent + "." + name;
  }

 private:
  std::string file_;
};

std::string resolve(const std::string& protocol_path, const std::string& value) {
  const fs::path p(value);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (fs::path(protocol_path).parent_path() / p).lexically_normal().string();
}

void read_subjects(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node s = r.child(root, "", "subjects", true);
  r.mapping(s, "subjects", {"count", "population_seed"});
  out.subjects = r.number<int>(s, "subjects", "count", out.subjects, 1, 1000);
  out.population_seed = r.number<std::uint64_t>(s, "subjects", "population_seed", out.population_seed, 0,
                                                std::numeric_limits<std::uint64_t>::max());
}

// One entry of calibration.mixed: `{manual: [ids]}` (the rest autonomous) or
// `{autonomous: [ids]}` (the rest manual), of switchable subtasks; returns
// the plan's autonomous subtasks in task order.
std::vector<int> read_mixed_plan(const Reader& r, const YAML::Node& entry, const std::string& key,
                                 const planner::Task& task) {
  r.mapping(entry, key, {"manual", "autonomous"});
  if (entry.size() != 1) r.fail(entry, key, "expected one of manual: [...] or autonomous: [...]");
  const std::string side = entry.begin()->first.Scalar();
  const YAML::Node ids = entry.begin()->second;
  const std::string list_key = key + "." + side;
  if (!ids.IsSequence() || ids.size() == 0)
    r.fail(Reader::at(entry, side, ids), list_key, "expected a list of subtask ids");
  const std::vector<int> switchable = task.switchable();
  std::vector<bool> named(task.subtasks.size(), false);
  for (const YAML::Node& id : ids) {
    const int s = id.IsScalar() ? task.subtask_index(id.Scalar()) : -1;
    if (s < 0) r.fail(id, list_key, Reader::shown(id) + " is not a subtask of " + task.name);
    if (std::find(switchable.begin(), switchable.end(), s) == switchable.end())
      r.fail(id, list_key, "'" + id.Scalar() + "' has one module only: it cannot be switched");
    if (named[static_cast<std::size_t>(s)]) r.fail(id, list_key, "'" + id.Scalar() + "' given twice");
    named[static_cast<std::size_t>(s)] = true;
  }
  if (ids.size() == switchable.size())
    r.fail(ids, list_key, "names every switchable subtask: that is the all-" + side + " plan, run anyway");
  std::vector<int> autonomous;
  for (const int s : switchable)
    if (named[static_cast<std::size_t>(s)] == (side == "autonomous")) autonomous.push_back(s);
  return autonomous;
}

void read_mixed(const Reader& r, const YAML::Node& c, CalibrationSpec& spec, const planner::Task& task) {
  const YAML::Node m = r.child(c, "calibration", "mixed", false);
  if (!m) return;
  if (!m.IsSequence()) r.fail(Reader::at(c, "mixed", m), "calibration.mixed", "expected a list of plans");
  for (std::size_t i = 0; i < m.size(); ++i) {
    const std::string key = "calibration.mixed[" + std::to_string(i) + "]";
    std::vector<int> plan = read_mixed_plan(r, m[i], key, task);
    if (std::find(spec.mixed.begin(), spec.mixed.end(), plan) != spec.mixed.end())
      r.fail(m[i], key, "the same plan as an earlier entry");
    spec.mixed.push_back(std::move(plan));
  }
}

void read_calibration(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node c = r.child(root, "", "calibration", true);
  r.mapping(c, "calibration", {"trials_per_mode", "estimate_from_trial", "rotate_branches", "per_node", "mixed"});
  CalibrationSpec& spec = out.calibration;
  spec.trials_per_mode = r.number<int>(c, "calibration", "trials_per_mode", spec.trials_per_mode, 1, 100);
  spec.estimate_from_trial =
      r.number<int>(c, "calibration", "estimate_from_trial", spec.estimate_from_trial, 1, spec.trials_per_mode);
  spec.rotate_branches = r.boolean(c, "calibration", "rotate_branches", spec.rotate_branches);
  spec.per_node = r.boolean(c, "calibration", "per_node", spec.per_node);
  read_mixed(r, c, spec, out.task);
}

std::vector<int> read_levels(const Reader& r, const YAML::Node& v, int max_level) {
  const YAML::Node n = r.child(v, "validation", "levels", false);
  std::vector<int> levels;
  if (!n || (n.IsScalar() && n.Scalar() == "all")) {
    for (int k = 0; k <= max_level; ++k) levels.push_back(k);
    return levels;
  }
  if (!n.IsSequence() || n.size() == 0) r.fail(n, "validation.levels", "expected `all` or a list of levels");
  for (std::size_t i = 0; i < n.size(); ++i) {
    int level = -1;
    try {
      level = n[i].as<int>();
    } catch (const YAML::Exception&) {
      r.fail(n[i], "validation.levels", "expected an integer level, got '" + n[i].Scalar() + "'");
    }
    if (level < 0 || level > max_level) {
      r.fail(n[i], "validation.levels",
             "level " + std::to_string(level) + " is not in 0.." + std::to_string(max_level) +
                 " (the task's switchable subtasks)");
    }
    if (std::find(levels.begin(), levels.end(), level) != levels.end())
      r.fail(n[i], "validation.levels", "level " + std::to_string(level) + " given twice");
    levels.push_back(level);
  }
  std::sort(levels.begin(), levels.end());
  return levels;
}

void read_validation(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node v = r.child(root, "", "validation", true);
  r.mapping(v, "validation", {"planner", "trials_per_level", "levels", "practice"});
  ValidationSpec& spec = out.validation;
  if (const YAML::Node p = v["planner"]) {
    if (p.IsScalar() && p.Scalar() == "vap+") {
      spec.planner = StudyPlanner::VapPlus;
    } else if (p.IsScalar() && p.Scalar() == "vap") {
      spec.planner = StudyPlanner::Vap;
    } else {
      r.fail(p, "validation.planner", "expected vap+ or vap, got '" + p.Scalar() + "'");
    }
  }
  spec.trials_per_level = r.number<int>(v, "validation", "trials_per_level", spec.trials_per_level, 1, 1000);
  spec.practice = r.number<int>(v, "validation", "practice", spec.practice, 0, 1000);
  spec.levels = read_levels(r, v, static_cast<int>(out.task.switchable().size()));
}

void read_restart_scene(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node n = r.child(root, "", "restart_scene", false);
  if (!n) return;
  if (n.IsScalar() && n.Scalar() == "same") {
    out.restart_scene = RestartScene::Same;
  } else if (n.IsScalar() && n.Scalar() == "new") {
    out.restart_scene = RestartScene::New;
  } else {
    r.fail(Reader::at(root, "restart_scene", n), "restart_scene", "expected same or new, got " + Reader::shown(n));
  }
}

// The task file and the scene profile the protocol names are loaded at
// once, so that a wrong name fails before any trial runs.
void load_task(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node task = r.child(root, "", "task", true);
  out.task_path = resolve(out.path, r.text(root, "", "task"));
  try {
    // Kept with the task: the estimates are written into this text at the
    // calibration's end, where a file edited meanwhile would no longer match.
    out.task_text = planner::read_task_text(out.task_path);
    out.task = planner::parse_task(out.task_text, out.task_path);
  } catch (const planner::TaskError& e) {
    r.fail(task, "task", e.what());
  }
}

void load_profile(const Reader& r, const YAML::Node& root, Protocol& out) {
  const YAML::Node file = r.child(root, "", "profiles_file", true);
  out.profiles_path = resolve(out.path, r.text(root, "", "profiles_file"));
  const std::string name = r.text(root, "", "profile");
  try {
    out.profile = sim::find_scene_profile(out.profiles_path, name);
  } catch (const sim::ProfileError& e) {
    r.fail(root["profile"], "profile", e.what());
  } catch (const std::exception& e) {
    r.fail(file, "profiles_file", e.what());
  }
}

}  // namespace

Protocol load_protocol(const std::string& path) {
  const Reader r(path);
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    r.fail_at(0, "(file)", "cannot read the protocol");
  } catch (const YAML::Exception& e) {
    r.fail_at(e.mark.line + 1, "(yaml)", e.msg);
  }
  r.mapping(root, "(root)",
            {"format", "name", "task", "profile", "profiles_file", "seed", "max_trial_s", "restart_scene", "subjects",
             "calibration", "validation"});
  Protocol out;
  out.path = path;
  const YAML::Node format = r.child(root, "", "format", true);
  if (!format.IsScalar() || format.Scalar() != kFormat)
    r.fail(format, "format", std::string("expected ") + kFormat + ", got '" + format.Scalar() + "'");
  load_task(r, root, out);
  out.name = root["name"] ? r.text(root, "", "name") : out.task.name;
  out.seed = r.number<std::uint64_t>(root, "", "seed", out.seed, 0, std::numeric_limits<std::uint64_t>::max());
  out.max_trial_s = r.number<double>(root, "", "max_trial_s", out.max_trial_s, 1.0, 86400.0);
  read_restart_scene(r, root, out);
  read_subjects(r, root, out);
  read_calibration(r, root, out);
  read_validation(r, root, out);
  // Last, so that the protocol's own keys are checked even when the
  // profiles file is at fault.
  load_profile(r, root, out);
  return out;
}

}  // namespace vap::study
