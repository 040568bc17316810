#include "planner/task.hpp"

namespace vap::planner {

const char* to_string(Mode mode) { return mode == Mode::Autonomous ? "autonomous" : "manual"; }

std::vector<int> Task::switchable() const {
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(subtasks.size()); ++i) {
    if (subtasks[i].switchable()) out.push_back(i);
  }
  return out;
}

int Task::subtask_index(const std::string& id) const {
  for (int i = 0; i < static_cast<int>(subtasks.size()); ++i) {
    if (subtasks[i].id == id) return i;
  }
  return -1;
}

int Task::node_index(const std::string& id) const {
  for (int i = 0; i < static_cast<int>(nodes.size()); ++i) {
    if (nodes[i].id == id) return i;
  }
  return -1;
}

Plan all_manual_plan(const Task& task) {
  Plan plan(task.subtasks.size(), Mode::Manual);
  for (std::size_t i = 0; i < task.subtasks.size(); ++i) {
    if (!task.subtasks[i].switchable()) plan[i] = task.subtasks[i].only_mode();
  }
  return plan;
}

Plan plan_with_autonomous(const Task& task, const std::vector<int>& autonomous) {
  Plan plan = all_manual_plan(task);
  for (int s : autonomous) {
    if (task.subtasks[s].switchable()) plan[s] = Mode::Autonomous;
  }
  return plan;
}

std::vector<int> autonomous_subtasks(const Task& task, const Plan& plan) {
  std::vector<int> out;
  for (int s : task.switchable()) {
    if (plan[s] == Mode::Autonomous) out.push_back(s);
  }
  return out;
}

}  // namespace vap::planner
