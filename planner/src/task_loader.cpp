#include "planner/task_loader.hpp"

#include "utf8.hpp"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

namespace vap::planner {

TaskError::TaskError(std::string file, SourceLocation location, const std::string& message)
    : std::runtime_error(file + ":" + std::to_string(location.line) + ":" +
                         std::to_string(location.column) + ": error: " + message),
      file_(std::move(file)),
      location_(location),
      message_(message) {}

namespace {

constexpr double kSumTolerance = 1e-9;  // docs/task-files.md §2: shares sum to 1 within 1e-9

SourceLocation location_of(const YAML::Mark& mark) {
  // yaml-cpp counts from 0 and gives -1 for nodes it made up.
  return {mark.line < 0 ? 1 : mark.line + 1, mark.column < 0 ? 1 : mark.column + 1};
}

SourceLocation location_of(const YAML::Node& node) { return location_of(node.Mark()); }

bool valid_id(const std::string& id) {
  if (id.empty()) return false;
  auto head = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; };
  if (!head(id[0])) return false;
  for (char c : id) {
    if (!head(c) && !(c >= '0' && c <= '9') && c != '-') return false;
  }
  return true;
}

const char* kind_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Scalar: return "a scalar";
    case YAML::NodeType::Null: return "null";
    default: return "nothing";
  }
}

// Turns one YAML document into a Task. Each helper checks the shape of one
// node and throws a TaskError pointing at it.
class Loader {
 public:
  // `text_bytes`: the file's size, which bounds how much the loader may read
  // (docs/task-files.md §3: no unbounded work, even through YAML aliases).
  Loader(std::string file, std::size_t text_bytes)
      : file_(std::move(file)), nodes_left_(kMaxYamlNodes), bytes_left_(2 * text_bytes + 1024) {}

  Task load(const YAML::Node& root);

 private:
  [[noreturn]] void fail(const YAML::Node& at, const std::string& message) const {
    throw TaskError(file_, location_of(at), message);
  }
  [[noreturn]] void fail(SourceLocation at, const std::string& message) const {
    throw TaskError(file_, at, message);
  }

  // A mapping whose keys are all in `allowed` and appear once; returns key -> value.
  std::map<std::string, YAML::Node> mapping(const YAML::Node& node, const std::string& what,
                                            std::initializer_list<const char*> allowed) const;
  const YAML::Node& sequence(const YAML::Node& node, const std::string& what) const;
  std::string scalar(const YAML::Node& node, const std::string& what) const;
  std::string identifier(const YAML::Node& node, const std::string& what) const;
  double number(const YAML::Node& node, const std::string& what) const;
  double probability(const YAML::Node& node, const std::string& what) const;
  double cost(const YAML::Node& node, const std::string& what) const;

  Module module(const YAML::Node& node, const std::string& what, ModuleLocation& where) const;
  void subtasks(const YAML::Node& node, Task& task);
  void graph(const YAML::Node& node, Task& task);
  Node node_header(const YAML::Node& node, std::map<std::string, YAML::Node>& fields);
  void node_body(Node& out, const std::map<std::string, YAML::Node>& fields, const Task& task);
  Group group(const YAML::Node& node, const Node& owner, const Task& task,
              const std::array<FailureTransition, 2>& node_failure);
  Edge edge(const std::map<std::string, YAML::Node>& fields, const YAML::Node& at, const Node& owner,
            const Task& task, bool& has_share, bool& has_p);
  std::array<FailureTransition, 2> failure(const YAML::Node& node, const Node& owner, const Task& task);
  FailureTransition failure_transition(const YAML::Node& node, const std::string& what);
  std::vector<Condition> conditions(const YAML::Node& node, const Task& task) const;
  int node_reference(const YAML::Node& node, const std::string& what);

  void check_success_cycles(const Task& task) const;
  int subtask_reference(const std::string& id) const;

  // An alias makes yaml-cpp share one node between many places, so a small
  // file can expand to an exponential number of groups, edges or copies of a
  // long string. Every node and scalar byte the loader reads is charged here;
  // a file without aliases never runs out.
  void charge_nodes(const YAML::Node& at, std::size_t count) const;
  void charge_bytes(const YAML::Node& at, std::size_t count) const;

  std::string file_;
  std::unordered_map<std::string, int> subtask_ids_;
  std::unordered_map<std::string, int> node_ids_;  // filled before any edge is read
  mutable std::size_t nodes_left_;
  mutable std::size_t bytes_left_;
};

void Loader::charge_nodes(const YAML::Node& at, std::size_t count) const {
  if (count > nodes_left_) {
    fail(at, "the task's aliases expand it to more than " + std::to_string(kMaxYamlNodes) + " YAML nodes");
  }
  nodes_left_ -= count;
}

void Loader::charge_bytes(const YAML::Node& at, std::size_t count) const {
  if (count > bytes_left_) fail(at, "the task's aliases expand its text to over twice the file's size");
  bytes_left_ -= count;
}

int Loader::subtask_reference(const std::string& id) const {
  auto it = subtask_ids_.find(id);
  return it == subtask_ids_.end() ? -1 : it->second;
}

std::map<std::string, YAML::Node> Loader::mapping(const YAML::Node& node, const std::string& what,
                                                  std::initializer_list<const char*> allowed) const {
  if (!node.IsMap()) fail(node, what + " must be a mapping, found " + kind_name(node));
  charge_nodes(node, node.size());
  std::map<std::string, YAML::Node> out;
  for (const auto& kv : node) {
    const YAML::Node& key = kv.first;
    if (!key.IsScalar()) fail(key, "keys of " + what + " must be plain names");
    const std::string name = key.Scalar();
    bool known = false;
    for (const char* a : allowed) known = known || name == a;
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      fail(key, "unknown key '" + name + "' in " + what + " (expected one of: " + list + ")");
    }
    if (!out.emplace(name, kv.second).second) fail(key, "duplicate key '" + name + "' in " + what);
  }
  return out;
}

const YAML::Node& Loader::sequence(const YAML::Node& node, const std::string& what) const {
  if (!node.IsSequence()) fail(node, what + " must be a list, found " + kind_name(node));
  charge_nodes(node, node.size());
  return node;
}

std::string Loader::scalar(const YAML::Node& node, const std::string& what) const {
  if (!node.IsScalar()) fail(node, what + " must be a scalar, found " + kind_name(node));
  charge_bytes(node, node.Scalar().size());
  return node.Scalar();
}

std::string Loader::identifier(const YAML::Node& node, const std::string& what) const {
  std::string id = scalar(node, what);
  if (!valid_id(id)) fail(node, what + " '" + id + "' is not a valid id ([A-Za-z_][A-Za-z0-9_-]*)");
  return id;
}

double Loader::number(const YAML::Node& node, const std::string& what) const {
  if (!node.IsScalar()) fail(node, what + " must be a number, found " + kind_name(node));
  charge_bytes(node, node.Scalar().size());
  double value = 0.0;
  if (!YAML::convert<double>::decode(node, value)) {
    fail(node, what + " must be a number, found '" + node.Scalar() + "'");
  }
  return value;
}

double Loader::probability(const YAML::Node& node, const std::string& what) const {
  const double p = number(node, what);
  if (!(p >= 0.0 && p <= 1.0)) fail(node, what + " must be in [0, 1], found " + node.Scalar());
  return p;
}

double Loader::cost(const YAML::Node& node, const std::string& what) const {
  const double c = number(node, what);
  if (!(c >= 0.0) || !std::isfinite(c)) {
    fail(node, what + " must be a finite number >= 0, found " + node.Scalar());
  }
  return c;
}

Module Loader::module(const YAML::Node& node, const std::string& what, ModuleLocation& where) const {
  auto f = mapping(node, what, {"p", "cost"});
  if (!f.count("p")) fail(node, what + " needs 'p'");
  if (!f.count("cost")) fail(node, what + " needs 'cost'");
  Module m;
  m.p = probability(f["p"], what + " p");
  m.cost = cost(f["cost"], what + " cost");
  where.p = location_of(f["p"]);
  where.cost = location_of(f["cost"]);
  return m;
}

void Loader::subtasks(const YAML::Node& node, Task& task) {
  for (const YAML::Node& item : sequence(node, "'subtasks'")) {
    auto f = mapping(item, "a subtask", {"id", "name", "autonomous", "manual", "behavior"});
    if (!f.count("id")) fail(item, "subtask needs an 'id'");
    Subtask s;
    s.id = identifier(f["id"], "subtask id");
    if (!subtask_ids_.emplace(s.id, static_cast<int>(task.subtasks.size())).second) {
      fail(f["id"], "duplicate subtask id '" + s.id + "'");
    }
    s.name = f.count("name") ? scalar(f["name"], "subtask name") : s.id;
    if (f.count("behavior")) s.behavior = identifier(f["behavior"], "subtask behavior");
    for (Mode m : {Mode::Autonomous, Mode::Manual}) {
      if (f.count(to_string(m))) {
        s.modules[index_of(m)] = module(f[to_string(m)], "subtask '" + s.id + "' " + to_string(m) + " module",
                                        s.module_locations[index_of(m)]);
      }
    }
    if (!s.modules[0] && !s.modules[1]) {
      fail(item, "subtask '" + s.id + "' needs an 'autonomous' or a 'manual' module (or both)");
    }
    s.location = location_of(item);
    task.subtasks.push_back(std::move(s));
  }
}

int Loader::node_reference(const YAML::Node& node, const std::string& what) {
  std::string id = identifier(node, what);
  auto it = node_ids_.find(id);
  if (it == node_ids_.end()) fail(node, what + " names unknown node '" + id + "'");
  return it->second;
}

FailureTransition Loader::failure_transition(const YAML::Node& node, const std::string& what) {
  auto f = mapping(node, what, {"cost", "goto"});
  FailureTransition t;
  if (f.count("cost")) t.cost = cost(f["cost"], what + " cost");
  if (f.count("goto")) t.goto_node = node_reference(f["goto"], what + " goto");
  return t;
}

std::array<FailureTransition, 2> Loader::failure(const YAML::Node& node, const Node& owner,
                                                  const Task& task) {
  const std::string what = "on_failure of node '" + owner.id + "'";
  if (!node.IsMap()) fail(node, what + " must be a mapping, found " + kind_name(node));
  const bool per_mode = node["autonomous"] || node["manual"];
  if (!per_mode) {
    FailureTransition t = failure_transition(node, what);
    return {t, t};
  }
  auto f = mapping(node, what, {"autonomous", "manual"});
  if (owner.subtask < 0) fail(node, what + ": per-module failure needs a node that names a subtask");
  const Subtask& s = task.subtasks[owner.subtask];
  std::array<FailureTransition, 2> out;
  for (Mode m : {Mode::Autonomous, Mode::Manual}) {
    const bool has_module = s.module(m).has_value();
    const bool given = f.count(to_string(m)) > 0;
    if (has_module && !given) {
      fail(node, what + " gives no '" + to_string(m) + "' failure, but subtask '" + s.id +
                     "' has that module");
    }
    if (!has_module && given) {
      fail(f[to_string(m)], what + ": subtask '" + s.id + "' has no " + to_string(m) + " module");
    }
    if (given) out[index_of(m)] = failure_transition(f[to_string(m)], what + " " + to_string(m));
  }
  return out;
}

std::vector<Condition> Loader::conditions(const YAML::Node& node, const Task& task) const {
  if (!node.IsMap()) fail(node, std::string("'when' must be a mapping of subtask id to mode, found ") + kind_name(node));
  charge_nodes(node, node.size());
  std::vector<Condition> out;
  std::set<int> seen;
  for (const auto& kv : node) {
    const std::string id = scalar(kv.first, "'when' key");
    const int s = subtask_reference(id);
    if (s < 0) fail(kv.first, "'when' names unknown subtask '" + id + "'");
    if (!seen.insert(s).second) fail(kv.first, "duplicate subtask '" + id + "' in 'when'");
    const std::string mode = scalar(kv.second, "'when' mode");
    Condition c{s, Mode::Autonomous};
    if (mode == "autonomous") {
      c.mode = Mode::Autonomous;
    } else if (mode == "manual") {
      c.mode = Mode::Manual;
    } else {
      fail(kv.second, "'when' mode must be 'autonomous' or 'manual', found '" + mode + "'");
    }
    if (!task.subtasks[s].module(c.mode)) {
      fail(kv.second, "'when' can never match: subtask '" + id + "' has no " + to_string(c.mode) + " module");
    }
    out.push_back(c);
  }
  return out;
}

Edge Loader::edge(const std::map<std::string, YAML::Node>& fields, const YAML::Node& at, const Node& owner,
                  const Task& task, bool& has_share, bool& has_p) {
  const std::string what = "edge of node '" + owner.id + "'";
  if (!fields.count("to")) fail(at, what + " needs 'to'");
  Edge e;
  e.location = location_of(at);
  const YAML::Node& to = fields.at("to");
  e.to = node_reference(to, what + " 'to'");
  has_share = fields.count("share") > 0;
  has_p = fields.count("p") > 0;
  if (has_share && has_p) fail(at, what + " gives both 'share' and 'p'");
  if (has_share) e.share = probability(fields.at("share"), what + " share");
  if (has_p) {
    const YAML::Node& p = fields.at("p");
    if (p.IsMap()) {
      auto f = mapping(p, what + " p", {"autonomous", "manual"});
      if (owner.subtask < 0) fail(p, what + ": per-module p needs a node that names a subtask");
      const Subtask& s = task.subtasks[owner.subtask];
      for (Mode m : {Mode::Autonomous, Mode::Manual}) {
        const bool has_module = s.module(m).has_value();
        const bool given = f.count(to_string(m)) > 0;
        if (has_module && !given) {
          fail(p, what + " gives no '" + to_string(m) + "' p, but subtask '" + s.id + "' has that module");
        }
        if (!has_module && given) fail(f[to_string(m)], what + ": subtask '" + s.id + "' has no " + to_string(m) + " module");
        if (given) e.p[index_of(m)] = probability(f[to_string(m)], what + " p " + to_string(m));
      }
    } else {
      const double value = probability(p, what + " p");
      e.p = {value, value};
    }
  }
  return e;
}

Group Loader::group(const YAML::Node& node, const Node& owner, const Task& task,
                    const std::array<FailureTransition, 2>& node_failure) {
  Group g;
  g.location = location_of(node);
  g.on_failure = node_failure;
  const bool inline_edge = node.IsMap() && !node["edges"];
  std::map<std::string, YAML::Node> f =
      inline_edge ? mapping(node, "a group of node '" + owner.id + "'", {"to", "share", "p", "when", "on_failure"})
                  : mapping(node, "a group of node '" + owner.id + "'", {"edges", "when", "on_failure"});
  if (f.count("when")) g.when = conditions(f["when"], task);
  if (f.count("on_failure")) g.on_failure = failure(f["on_failure"], owner, task);

  int with_share = 0, with_p = 0;
  YAML::Node first_share, first_p;
  auto add = [&](const std::map<std::string, YAML::Node>& fields, const YAML::Node& at) {
    bool has_share = false, has_p = false;
    g.edges.push_back(edge(fields, at, owner, task, has_share, has_p));
    if (has_share && !with_share++) first_share = at;
    if (has_p && !with_p++) first_p = at;
  };
  if (inline_edge) {
    add(f, node);
  } else {
    const YAML::Node& edges = sequence(f["edges"], "'edges' of node '" + owner.id + "'");
    if (edges.size() == 0) fail(edges, "'edges' of node '" + owner.id + "' is empty");
    for (const YAML::Node& e : edges) {
      add(mapping(e, "an edge of node '" + owner.id + "'", {"to", "share", "p"}), e);
    }
  }
  const int n = static_cast<int>(g.edges.size());
  if (with_share && with_p) {
    fail(with_share < with_p ? first_share : first_p,
         "group of node '" + owner.id + "' mixes 'share' and explicit 'p' edges");
  }
  if (with_p) {
    if (with_p != n) fail(node, "group of node '" + owner.id + "': give 'p' on every edge or on none");
    g.explicit_p = true;
    for (Mode m : {Mode::Autonomous, Mode::Manual}) {
      double sum = 0.0;
      for (const Edge& e : g.edges) sum += e.p[index_of(m)];
      if (sum > 1.0 + kSumTolerance) {
        std::ostringstream msg;
        msg << "explicit probabilities of a group of node '" << owner.id << "' sum to " << sum
            << " (above 1)" << (owner.subtask >= 0 ? std::string(" for the ") + to_string(m) + " module" : "");
        fail(node, msg.str());
      }
    }
  } else if (with_share) {
    if (with_share != n) fail(node, "group of node '" + owner.id + "': give 'share' on every edge or on none");
    double sum = 0.0;
    for (const Edge& e : g.edges) sum += e.share;
    if (std::fabs(sum - 1.0) > kSumTolerance) {
      std::ostringstream msg;
      msg.precision(12);
      msg << "shares of a group of node '" << owner.id << "' sum to " << sum << ", not 1";
      fail(node, msg.str());
    }
  } else {
    for (Edge& e : g.edges) e.share = 1.0 / n;
  }
  return g;
}

Node Loader::node_header(const YAML::Node& node, std::map<std::string, YAML::Node>& fields) {
  fields = mapping(node, "a node", {"id", "subtask", "next", "on_failure"});
  if (!fields.count("id")) fail(node, "node needs an 'id'");
  Node out;
  out.id = identifier(fields["id"], "node id");
  out.location = location_of(node);
  if (fields.count("subtask")) {
    const std::string s = identifier(fields["subtask"], "node subtask");
    out.subtask = subtask_reference(s);
    if (out.subtask < 0) fail(fields["subtask"], "node '" + out.id + "' names unknown subtask '" + s + "'");
  }
  return out;
}

void Loader::node_body(Node& out, const std::map<std::string, YAML::Node>& fields, const Task& task) {
  std::array<FailureTransition, 2> node_failure{};
  if (fields.count("on_failure")) node_failure = failure(fields.at("on_failure"), out, task);
  if (!fields.count("next")) return;
  const YAML::Node& next = sequence(fields.at("next"), "'next' of node '" + out.id + "'");
  if (next.size() == 0) fail(next, "'next' of node '" + out.id + "' is empty");
  for (const YAML::Node& g : next) out.groups.push_back(group(g, out, task, node_failure));
}

void Loader::graph(const YAML::Node& node, Task& task) {
  auto f = mapping(node, "'graph'", {"start", "goal", "nodes"});
  for (const char* key : {"start", "goal", "nodes"}) {
    if (!f.count(key)) fail(node, std::string("'graph' needs '") + key + "'");
  }
  const YAML::Node& nodes = sequence(f["nodes"], "'graph' 'nodes'");
  // Two passes: ids first, so edges may point forward.
  std::vector<std::map<std::string, YAML::Node>> fields(nodes.size());
  std::size_t i = 0;
  for (const YAML::Node& n : nodes) {
    Node header = node_header(n, fields[i]);
    if (!node_ids_.emplace(header.id, static_cast<int>(task.nodes.size())).second) {
      fail(fields[i]["id"], "duplicate node id '" + header.id + "'");
    }
    task.nodes.push_back(std::move(header));
    ++i;
  }
  const std::string start = identifier(f["start"], "'graph' start");
  const std::string goal = identifier(f["goal"], "'graph' goal");
  if (!node_ids_.count(start)) fail(f["start"], "start node '" + start + "' is not among the nodes");
  if (!node_ids_.count(goal)) fail(f["goal"], "goal node '" + goal + "' is not among the nodes");
  if (start == goal) fail(f["goal"], "the goal cannot be the start node");
  task.start = node_ids_[start];
  task.goal = node_ids_[goal];

  i = 0;
  for (const YAML::Node& n : nodes) {
    Node& out = task.nodes[i];
    const bool is_goal = static_cast<int>(i) == task.goal;
    const bool is_start = static_cast<int>(i) == task.start;
    if (is_goal && fields[i].count("next")) fail(fields[i]["next"], "the goal '" + out.id + "' cannot have 'next'");
    if (is_goal && fields[i].count("subtask")) fail(fields[i]["subtask"], "the goal '" + out.id + "' cannot name a subtask");
    if (is_goal && fields[i].count("on_failure")) fail(fields[i]["on_failure"], "the goal '" + out.id + "' cannot have 'on_failure'");
    if (is_start && fields[i].count("subtask")) fail(fields[i]["subtask"], "the start '" + out.id + "' cannot name a subtask");
    if (!is_goal && !fields[i].count("next")) fail(n, "node '" + out.id + "' needs 'next' (only the goal has none)");
    node_body(out, fields[i], task);
    ++i;
  }
  check_success_cycles(task);
}

// docs/task-files.md §3: cycles are allowed only through `goto`. Iterative DFS, so a
// long chain cannot overflow the stack.
void Loader::check_success_cycles(const Task& task) const {
  const int n = static_cast<int>(task.nodes.size());
  std::vector<std::uint8_t> state(n, 0);  // 0 new, 1 on stack, 2 done
  std::vector<int> parent(n, -1);
  struct Frame {
    int node;
    std::size_t group, edge;
  };
  for (int root = 0; root < n; ++root) {
    if (state[root]) continue;
    std::vector<Frame> stack{{root, 0, 0}};
    state[root] = 1;
    while (!stack.empty()) {
      Frame& fr = stack.back();
      const Node& node = task.nodes[fr.node];
      if (fr.group >= node.groups.size()) {
        state[fr.node] = 2;
        stack.pop_back();
        continue;
      }
      const Group& g = node.groups[fr.group];
      if (fr.edge >= g.edges.size()) {
        ++fr.group;
        fr.edge = 0;
        continue;
      }
      const Edge& e = g.edges[fr.edge++];
      if (state[e.to] == 1) {
        std::string path = task.nodes[e.to].id;
        bool in_cycle = false;
        for (const Frame& f : stack) {
          in_cycle = in_cycle || f.node == e.to;
          if (in_cycle && f.node != e.to) path += " -> " + task.nodes[f.node].id;
        }
        path += " -> " + task.nodes[e.to].id;
        fail(e.location, "cycle through success edges ('to') alone: " + path +
                             " (cycles are allowed only through 'goto')");
      }
      if (state[e.to] == 0) {
        state[e.to] = 1;
        stack.push_back({e.to, 0, 0});
      }
    }
  }
}

Task Loader::load(const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) fail(SourceLocation{1, 1}, "the file is empty (expected a vap-task/1 mapping)");
  auto f = mapping(root, "the task file", {"format", "name", "cost_unit", "subtasks", "graph"});
  if (!f.count("format")) fail(root, "missing 'format: vap-task/1'");
  const std::string format = scalar(f["format"], "'format'");
  if (format != "vap-task/1") fail(f["format"], "unsupported format '" + format + "' (expected vap-task/1)");
  for (const char* key : {"subtasks", "graph"}) {
    if (!f.count(key)) fail(root, std::string("missing '") + key + "'");
  }
  Task task;
  task.name = f.count("name") ? scalar(f["name"], "'name'") : std::string();
  task.cost_unit = f.count("cost_unit") ? scalar(f["cost_unit"], "'cost_unit'") : std::string();
  subtasks(f["subtasks"], task);
  graph(f["graph"], task);
  return task;
}


// Task files are UTF-8 text (a leading byte order mark is allowed). Rejects a
// NUL byte or an invalid UTF-8 sequence where it is, counting columns in bytes
// as yaml-cpp does (the byte order mark takes no column).
void check_text(const std::string& text, const std::string& file) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t size = text.size();
  std::size_t i = 0;
  if (size >= 3 && bytes[0] == 0xEF && bytes[1] == 0xBB && bytes[2] == 0xBF) i = 3;
  int line = 1;
  std::size_t line_start = i;
  while (i < size) {
    const unsigned char c = bytes[i];
    auto where = [&] { return SourceLocation{line, static_cast<int>(i - line_start) + 1}; };
    if (c == 0) throw TaskError(file, where(), "binary data (a NUL byte) in a YAML file");
    if (c < 0x80) {
      if (c == '\n') {
        ++line;
        line_start = i + 1;
      }
      ++i;
      continue;
    }
    const std::size_t length = detail::utf8_sequence_length(bytes, i, size);
    if (length == 0) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", c);
      throw TaskError(file, where(), std::string("invalid UTF-8 (byte ") + hex + "): task files are UTF-8 text");
    }
    i += length;
  }
}

// Reads the YAML events once, without building yaml-cpp's tree (which costs
// some hundred bytes a node): rejects syntax errors, a second document and
// more than kMaxYamlNodes nodes, and remembers where the deepest collection
// began, since yaml-cpp's nesting-depth error points past the whole flow
// collection.
class EventScan : public YAML::EventHandler {
 public:
  explicit EventScan(const std::string& file) : file_(file) {}

  YAML::Mark last_collection() const { return last_collection_; }
  YAML::Mark document() const { return document_; }

  void OnDocumentStart(const YAML::Mark& mark) override { document_ = mark; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { count(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { count(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t, const std::string&) override {
    count(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    count(mark);
    last_collection_ = mark;
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    count(mark);
    last_collection_ = mark;
  }
  void OnMapEnd() override {}

 private:
  void count(const YAML::Mark& mark) {
    if (++nodes_ > kMaxYamlNodes) {
      throw TaskError(file_, location_of(mark),
                      "more than " + std::to_string(kMaxYamlNodes) + " YAML nodes in the file");
    }
  }

  const std::string& file_;
  std::size_t nodes_ = 0;
  YAML::Mark last_collection_ = YAML::Mark::null_mark();
  YAML::Mark document_ = YAML::Mark::null_mark();
};

void scan_events(const std::string& text, const std::string& file) {
  std::istringstream in(text);
  EventScan scan(file);
  try {
    YAML::Parser parser(in);
    if (parser.HandleNextDocument(scan) && parser.HandleNextDocument(scan)) {
      throw TaskError(file, location_of(scan.document()), "a second YAML document (a task file holds one)");
    }
  } catch (const YAML::DeepRecursion&) {
    throw TaskError(file, location_of(scan.last_collection()),
                    "YAML nesting too deep: lists and mappings nested some hundreds of levels");
  } catch (const YAML::Exception& e) {
    throw TaskError(file, location_of(e.mark), "YAML syntax: " + e.msg);
  }
}

}  // namespace

Task parse_task(const std::string& text, const std::string& file) {
  if (text.size() > kMaxTaskFileBytes) {
    throw TaskError(file, {1, 1},
                    "file is " + std::to_string(text.size()) + " bytes, over the limit of " +
                        std::to_string(kMaxTaskFileBytes) + " (16 MiB)");
  }
  check_text(text, file);
  scan_events(text, file);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw TaskError(file, location_of(e.mark), "YAML syntax: " + e.msg);
  }
  try {
    return Loader(file, text.size()).load(root);
  } catch (const YAML::Exception& e) {
    // yaml-cpp may still throw on odd nodes (e.g. a bad conversion).
    throw TaskError(file, location_of(e.mark), e.msg);
  }
}

std::string read_task_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TaskError(path, {1, 1}, "cannot open the file");
  std::string text;
  char buffer[65536];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxTaskFileBytes) {
      throw TaskError(path, {1, 1},
                      "file is over the limit of " + std::to_string(kMaxTaskFileBytes) + " bytes (16 MiB)");
    }
  }
  if (in.bad()) throw TaskError(path, {1, 1}, "cannot read the file");
  return text;
}

Task load_task_file(const std::string& path) { return parse_task(read_task_text(path), path); }

}  // namespace vap::planner
