#include "planner/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <vector>

namespace vap::planner {

namespace {

using Json = nlohmann::ordered_json;

// A number, or null when it is not finite (an infeasible cost).
Json number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json id_array(const Task& task, const std::vector<int>& subtasks) {
  Json out = Json::array();
  for (int s : subtasks) out.push_back(task.subtasks[s].id);
  return out;
}

void write_json(std::ostream& out, const Json& j) {
  // Invalid UTF-8 cannot come from a loaded task (the loader refuses it);
  // replacing it keeps the output valid JSON whatever happens.
  out << j.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
}

}  // namespace

std::string json_number(double value) { return Json(number(value)).dump(); }

namespace {

std::string cost_text(double value) {
  if (!std::isfinite(value)) return "infeasible";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.2f", value);
  return buffer;
}

std::string with_unit(const Task& task, double value) {
  std::string text = cost_text(value);
  if (std::isfinite(value) && !task.cost_unit.empty()) text += " " + task.cost_unit;
  return text;
}

std::string id_list(const Task& task, const std::vector<int>& subtasks, const char* empty = "-") {
  if (subtasks.empty()) return empty;
  std::string out;
  for (int s : subtasks) out += (out.empty() ? "" : ", ") + task.subtasks[s].id;
  return out;
}

std::string pad(const std::string& text, std::size_t width, bool right = false) {
  if (text.size() >= width) return text;
  const std::string fill(width - text.size(), ' ');
  return right ? fill + text : text + fill;
}

}  // namespace

void write_analysis_text(std::ostream& out, const Task& task, const Analysis& a) {
  const int k = static_cast<int>(a.switchable.size());
  out << "Task: " << (task.name.empty() ? "(unnamed)" : task.name) << "  (" << task.subtasks.size() << " subtasks, "
      << k << " switchable";
  if (!task.cost_unit.empty()) out << ", cost in " << task.cost_unit;
  out << ")\n\n";

  out << "VAP+ autonomy levels (level = number of autonomous subtasks; A = autonomous, M = manual)\n";
  std::size_t label = std::string("Expected cost").size();
  for (const Subtask& s : task.subtasks) label = std::max(label, s.id.size());
  std::size_t cell = 6;
  for (const auto& l : a.vap_plus.levels) cell = std::max(cell, cost_text(l.expected_cost).size() + 1);
  for (int s : a.switchable) cell = std::max(cell, task.subtasks[s].id.size() + 1);

  out << pad("Level", label);
  for (const auto& l : a.vap_plus.levels) out << pad(std::to_string(l.level), cell, true);
  out << "\n";
  for (int s = 0; s < static_cast<int>(task.subtasks.size()); ++s) {
    const Subtask& st = task.subtasks[s];
    out << pad(st.id, label);
    for (const auto& l : a.vap_plus.levels) {
      std::string mark;
      if (!st.switchable()) {
        mark = st.only_mode() == Mode::Autonomous ? "A" : "M";
      } else {
        mark = std::find(l.autonomous.begin(), l.autonomous.end(), s) != l.autonomous.end() ? "A" : "M";
      }
      out << pad(mark, cell, true);
    }
    out << (st.switchable() ? "" : "   (fixed)") << "\n";
  }
  out << pad("Expected cost", label);
  for (const auto& l : a.vap_plus.levels) out << pad(cost_text(l.expected_cost), cell, true);
  out << "\n" << pad("Flipped", label);
  for (const auto& l : a.vap_plus.levels) {
    out << pad(l.flipped < 0 ? "-" : task.subtasks[l.flipped].id, cell, true);
  }
  out << "\n" << pad("Optimum", label);
  for (const auto& l : a.vap_plus.levels) out << pad(l.level == a.vap_plus.optimal_level ? "*" : "", cell, true);
  out << "\n\n";

  if (a.vap_plus.optimal_level >= 0) {
    const auto& best = a.vap_plus.levels[a.vap_plus.optimal_level];
    out << "Optimal level: " << best.level << " of " << k << ", expected cost " << with_unit(task, best.expected_cost)
        << ", autonomous: " << id_list(task, best.autonomous, "none") << "\n";
  } else {
    out << "Optimal level: none (every level is infeasible)\n";
  }
  if (a.vap_plus.convex) {
    out << "Cost curve: convex\n";
  } else {
    out << "Cost curve: not convex (first fails at level " << a.vap_plus.convexity_fails_at << ")\n";
  }
  out << "All manual: " << with_unit(task, a.all_manual) << "; all autonomous: " << with_unit(task, a.all_autonomous)
      << "\n\n";

  out << "VAP levels (ranking by autonomous success probability: " << id_list(task, a.vap_ranking, "none") << ")\n";
  for (const auto& l : a.vap_levels) {
    out << "  level " << pad(std::to_string(l.level), 3) << pad(with_unit(task, l.expected_cost), 14, true)
        << "   autonomous: " << id_list(task, l.autonomous, "none") << "\n";
  }
  out << "\n";
  if (a.exact) {
    out << "Exact optimum: expected cost " << with_unit(task, a.exact->expected_cost)
        << ", autonomous: " << id_list(task, a.exact->autonomous, "none") << " (" << a.exact->plans_evaluated
        << " plans evaluated)\n";
    if (a.greedy_gap) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%.4g%%", *a.greedy_gap * 100.0);
      out << "Greedy gap: " << buffer << " (VAP+ optimum vs exact optimum)\n";
    } else {
      out << "Greedy gap: undefined (no finite optimum)\n";
    }
  } else {
    out << "Exact optimum: not computed (--no-exact, or more switchable subtasks than --exact-limit)\n";
  }
}

void write_analysis_json(std::ostream& out, const Task& task, const Analysis& a) {
  Json vap_levels = Json::array();
  for (const auto& l : a.vap_levels) {
    vap_levels.push_back(
        {{"level", l.level}, {"autonomous", id_array(task, l.autonomous)}, {"expected_cost", number(l.expected_cost)}});
  }
  Json plus_levels = Json::array();
  for (const auto& l : a.vap_plus.levels) {
    plus_levels.push_back({{"level", l.level},
                           {"autonomous", id_array(task, l.autonomous)},
                           {"flipped", l.flipped < 0 ? Json(nullptr) : Json(task.subtasks[l.flipped].id)},
                           {"expected_cost", number(l.expected_cost)}});
  }
  Json exact(nullptr);
  if (a.exact) {
    exact = {{"autonomous", id_array(task, a.exact->autonomous)},
             {"expected_cost", number(a.exact->expected_cost)},
             {"plans_evaluated", a.exact->plans_evaluated},
             {"greedy_gap", a.greedy_gap ? number(*a.greedy_gap) : Json(nullptr)}};
  }
  Json j;
  j["format"] = "vap-plan/1";
  j["task"] = task.name;
  j["cost_unit"] = task.cost_unit;
  j["switchable"] = id_array(task, a.switchable);
  j["all_manual"] = {{"expected_cost", number(a.all_manual)}};
  j["all_autonomous"] = {{"expected_cost", number(a.all_autonomous)}};
  j["vap"] = {{"ranking", id_array(task, a.vap_ranking)}, {"levels", std::move(vap_levels)}};
  j["vap_plus"] = {{"levels", std::move(plus_levels)},
                   {"optimal_level", a.vap_plus.optimal_level < 0 ? Json(nullptr) : Json(a.vap_plus.optimal_level)},
                   {"convex", a.vap_plus.convex}};
  j["exact"] = std::move(exact);
  write_json(out, j);
}

void write_evaluation_text(std::ostream& out, const Task& task, const Plan& plan, const Evaluation& e) {
  out << "Plan:";
  for (std::size_t s = 0; s < task.subtasks.size(); ++s) {
    out << " " << task.subtasks[s].id << "=" << to_string(plan[s]);
  }
  out << "\nExpected cost: " << with_unit(task, e.expected_cost) << "\n\n";
  std::size_t label = 4;
  for (const Node& n : task.nodes) label = std::max(label, n.id.size());
  out << pad("Node", label) << pad("Expected cost", 16, true) << "  Group  Subtask\n";
  for (std::size_t n = 0; n < task.nodes.size(); ++n) {
    const Node& node = task.nodes[n];
    out << pad(node.id, label) << pad(cost_text(e.node_costs[n]), 16, true) << "  "
        << pad(e.node_groups[n] < 0 ? "-" : std::to_string(e.node_groups[n]), 5) << "  "
        << (node.subtask < 0 ? "-" : task.subtasks[node.subtask].id) << "\n";
  }
}

void write_evaluation_json(std::ostream& out, const Task& task, const Evaluation& e) {
  Json nodes = Json::object();
  for (std::size_t n = 0; n < task.nodes.size(); ++n) {
    const bool grouped = std::isfinite(e.node_costs[n]) && e.node_groups[n] >= 0;
    nodes[task.nodes[n].id] = {{"expected_cost", number(e.node_costs[n])},
                               {"group", grouped ? Json(e.node_groups[n]) : Json(nullptr)}};
  }
  Json j;
  j["expected_cost"] = number(e.expected_cost);
  j["feasible"] = e.feasible();
  j["nodes"] = std::move(nodes);
  write_json(out, j);
}

}  // namespace vap::planner
