// The task model of docs/task-files.md §2: subtasks with their modules and the task
// graph, after validation. Ids are resolved to indices so the evaluator never
// looks anything up by name.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vap::planner {

enum class Mode : std::uint8_t { Autonomous = 0, Manual = 1 };

const char* to_string(Mode mode);
constexpr int index_of(Mode mode) { return static_cast<int>(mode); }

// Where a YAML node was found, 1-based, for error messages.
struct SourceLocation {
  int line = 0;
  int column = 0;
};

struct Module {
  double p = 0.0;     // probability that the module succeeds
  double cost = 0.0;  // cost per execution, >= 0
};

// Where a module's `p` and `cost` values were written in the task file: the
// first character of each scalar (1-based line; column in bytes, as yaml-cpp
// counts them). Lets `vap-stats --into` replace the numbers in the text while
// keeping the file's comments and layout. {0, 0} for tasks not read from text.
struct ModuleLocation {
  SourceLocation p;
  SourceLocation cost;
};

struct Subtask {
  std::string id;
  std::string name;      // display name; the id when the file gives none
  std::string behavior;  // station behaviour binding; ignored by the planner
  std::array<std::optional<Module>, 2> modules;  // indexed by Mode
  std::array<ModuleLocation, 2> module_locations;  // indexed by Mode; see ModuleLocation
  SourceLocation location;

  const std::optional<Module>& module(Mode mode) const { return modules[index_of(mode)]; }
  bool switchable() const { return modules[0].has_value() && modules[1].has_value(); }
  // The mode of a fixed subtask (only meaningful when !switchable()).
  Mode only_mode() const { return modules[0] ? Mode::Autonomous : Mode::Manual; }
};

// What happens when a group's module fails: pay `cost`, then continue at
// `goto_node`, or end the trial when it is kNoNode.
struct FailureTransition {
  double cost = 0.0;
  int goto_node = -1;
};
constexpr int kNoNode = -1;

struct Edge {
  int to = kNoNode;
  // Either a share of the module's success probability or explicit
  // probabilities per mode (docs/task-files.md §2: never mixed within a group).
  double share = 0.0;
  std::array<double, 2> p{0.0, 0.0};
  SourceLocation location;
};

struct Condition {
  int subtask = -1;
  Mode mode = Mode::Autonomous;
};

struct Group {
  std::vector<Edge> edges;
  bool explicit_p = false;
  std::vector<Condition> when;
  std::array<FailureTransition, 2> on_failure;  // indexed by the mode that ran
  SourceLocation location;
};

struct Node {
  std::string id;
  int subtask = -1;  // -1 for start, goal and pass-through nodes
  std::vector<Group> groups;
  SourceLocation location;
};

struct Task {
  std::string name;
  std::string cost_unit;
  std::vector<Subtask> subtasks;  // file order: breaks every tie
  std::vector<Node> nodes;        // file order: group indices are per node
  int start = kNoNode;
  int goal = kNoNode;

  // Indices of the switchable subtasks, in file order.
  std::vector<int> switchable() const;
  int subtask_index(const std::string& id) const;  // -1 when unknown
  int node_index(const std::string& id) const;     // -1 when unknown
};

// A plan: the mode of every subtask (fixed subtasks hold their only mode).
using Plan = std::vector<Mode>;

// All switchable subtasks manual, fixed ones in their only mode.
Plan all_manual_plan(const Task& task);
// The plan that runs exactly the switchable subtasks in `autonomous`
// (indices into task.subtasks) autonomously.
Plan plan_with_autonomous(const Task& task, const std::vector<int>& autonomous);
// Switchable subtasks run autonomously under `plan`, in file order.
std::vector<int> autonomous_subtasks(const Task& task, const Plan& plan);

}  // namespace vap::planner
