#include "planner/report.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

namespace vap::planner {

std::string json_number(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, result.ptr);
  // Keep integral values visibly floating point ("16.0", not "16").
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
          out += buffer;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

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

std::string json_id_list(const Task& task, const std::vector<int>& subtasks) {
  std::string out = "[";
  for (std::size_t i = 0; i < subtasks.size(); ++i) {
    out += (i ? ", " : "") + json_string(task.subtasks[subtasks[i]].id);
  }
  return out + "]";
}

std::string pad(const std::string& text, std::size_t width, bool right = false) {
  if (text.size() >= width) return text;
  const std::string fill(width - text.size(), ' ');
  return right ? fill + text : text + fill;
}

}  // namespace

void write_analysis_text(std::ostream& out, const Task& task, const Analysis& a) {
  const int k = static_cast<int>(a.switchable.size());
  out << "Task: " << (task.name.empty() ? "(unnamed)" : task.name) << "  (" << task.subtasks.size()
      << " subtasks, " << k << " switchable";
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
  out << "{\n";
  out << "  \"format\": \"vap-plan/1\",\n";
  out << "  \"task\": " << json_string(task.name) << ",\n";
  out << "  \"cost_unit\": " << json_string(task.cost_unit) << ",\n";
  out << "  \"switchable\": " << json_id_list(task, a.switchable) << ",\n";
  out << "  \"all_manual\": {\"expected_cost\": " << json_number(a.all_manual) << "},\n";
  out << "  \"all_autonomous\": {\"expected_cost\": " << json_number(a.all_autonomous) << "},\n";
  out << "  \"vap\": {\"ranking\": " << json_id_list(task, a.vap_ranking) << ",\n          \"levels\": [";
  for (std::size_t i = 0; i < a.vap_levels.size(); ++i) {
    const auto& l = a.vap_levels[i];
    out << (i ? ",\n                     " : "") << "{\"level\": " << l.level
        << ", \"autonomous\": " << json_id_list(task, l.autonomous)
        << ", \"expected_cost\": " << json_number(l.expected_cost) << "}";
  }
  out << "]},\n";
  out << "  \"vap_plus\": {\"levels\": [";
  for (std::size_t i = 0; i < a.vap_plus.levels.size(); ++i) {
    const auto& l = a.vap_plus.levels[i];
    out << (i ? ",\n                          " : "") << "{\"level\": " << l.level
        << ", \"autonomous\": " << json_id_list(task, l.autonomous) << ", \"flipped\": "
        << (l.flipped < 0 ? std::string("null") : json_string(task.subtasks[l.flipped].id))
        << ", \"expected_cost\": " << json_number(l.expected_cost) << "}";
  }
  out << "],\n               \"optimal_level\": "
      << (a.vap_plus.optimal_level < 0 ? std::string("null") : std::to_string(a.vap_plus.optimal_level))
      << ", \"convex\": " << (a.vap_plus.convex ? "true" : "false") << "},\n";
  out << "  \"exact\": ";
  if (a.exact) {
    out << "{\"autonomous\": " << json_id_list(task, a.exact->autonomous)
        << ", \"expected_cost\": " << json_number(a.exact->expected_cost)
        << ", \"plans_evaluated\": " << a.exact->plans_evaluated
        << ", \"greedy_gap\": " << (a.greedy_gap ? json_number(*a.greedy_gap) : std::string("null")) << "}\n";
  } else {
    out << "null\n";
  }
  out << "}\n";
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
  out << "{\"expected_cost\": " << json_number(e.expected_cost)
      << ", \"feasible\": " << (e.feasible() ? "true" : "false") << ", \"nodes\": {";
  for (std::size_t n = 0; n < task.nodes.size(); ++n) {
    const bool finite = std::isfinite(e.node_costs[n]);
    out << (n ? ", " : "") << json_string(task.nodes[n].id) << ": {\"expected_cost\": " << json_number(e.node_costs[n])
        << ", \"group\": "
        << (finite && e.node_groups[n] >= 0 ? std::to_string(e.node_groups[n]) : std::string("null")) << "}";
  }
  out << "}}\n";
}

}  // namespace vap::planner
