#include "planner/vap_plan_cli.hpp"

#include <exception>
#include <optional>
#include <sstream>

#include "planner/analysis.hpp"
#include "planner/report.hpp"
#include "planner/task_loader.hpp"

namespace vap::planner {

namespace {

constexpr const char* kUsage =
    R"(Usage: vap-plan TASK.yaml [--json] [--eval PLAN] [--exact-limit N] [--no-exact]

Plans levels of autonomy for a task file (format vap-task/1; see docs/task-files.md).

Without --eval it prints the VAP+ level table (rows: subtasks, columns:
levels 0..K, where a level is the number of subtasks run autonomously;
A = autonomous, M = manual), the expected cost of each level with the optimum
marked, the VAP levels (subtasks ranked by autonomous success probability),
and the exact optimum over all 2^K plans with the greedy gap.

Options:
  --json             print one JSON object (format vap-plan/1) instead of text
  --eval PLAN        evaluate one plan instead, PLAN = id=autonomous,id2=manual,...
                     (switchable subtasks not named run manually); with --json
                     prints {"expected_cost", "feasible", "nodes"}
  --exact-limit N    largest number of switchable subtasks for the exact
                     search (default 22, at most 62; time grows as 2^N)
  --no-exact         skip the exact search ("exact": null)
  -h, --help         show this help

Exit codes: 0 success, 2 invalid task file or arguments
(FILE:LINE:COL: error: ...), 1 anything else.
)";

struct Options {
  std::string task;
  bool json = false;
  std::optional<std::string> eval;
  AnalysisOptions analysis;
};

struct UsageError {
  std::string message;
};

Options parse_arguments(const std::vector<std::string>& args, bool& help) {
  Options o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* name) {
      if (i + 1 >= args.size()) throw UsageError{std::string(name) + " needs a value"};
      return args[++i];
    };
    if (a == "-h" || a == "--help") {
      help = true;
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--no-exact") {
      o.analysis.exact = false;
    } else if (a == "--eval") {
      if (o.eval) throw UsageError{"--eval given twice"};
      o.eval = value("--eval");
    } else if (a == "--exact-limit") {
      const std::string v = value("--exact-limit");
      std::size_t used = 0;
      int n = -1;
      try {
        n = std::stoi(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size() || n < 0 || n > 62) {
        throw UsageError{"--exact-limit must be a whole number from 0 to 62, got '" + v + "'"};
      }
      o.analysis.exact_limit = n;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      throw UsageError{"unknown option '" + a + "'"};
    } else {
      if (!o.task.empty()) throw UsageError{"one task file only (got '" + o.task + "' and '" + a + "')"};
      o.task = a;
    }
  }
  if (!help && o.task.empty()) throw UsageError{"no task file given"};
  return o;
}

Plan parse_plan(const Task& task, const std::string& spec) {
  Plan plan = all_manual_plan(task);
  std::vector<bool> named(task.subtasks.size(), false);
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw UsageError{"--eval: '" + item + "' is not id=autonomous or id=manual"};
    const std::string id = item.substr(0, eq), mode = item.substr(eq + 1);
    const int s = task.subtask_index(id);
    if (s < 0) throw UsageError{"--eval: unknown subtask '" + id + "'"};
    if (named[s]) throw UsageError{"--eval: subtask '" + id + "' named twice"};
    named[s] = true;
    Mode m;
    if (mode == "autonomous" || mode == "A") {
      m = Mode::Autonomous;
    } else if (mode == "manual" || mode == "M") {
      m = Mode::Manual;
    } else {
      throw UsageError{"--eval: mode of '" + id + "' must be autonomous or manual, got '" + mode + "'"};
    }
    if (!task.subtasks[s].module(m)) {
      throw UsageError{"--eval: subtask '" + id + "' has no " + std::string(to_string(m)) + " module"};
    }
    plan[s] = m;
  }
  return plan;
}

}  // namespace

int run_vap_plan(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  try {
    bool help = false;
    const Options o = parse_arguments(args, help);
    if (help) {
      out << kUsage;
      return kExitOk;
    }
    const Task task = load_task_file(o.task);
    if (o.eval) {
      const Plan plan = parse_plan(task, *o.eval);
      const Evaluation e = evaluate_plan(task, plan);
      if (o.json) {
        write_evaluation_json(out, task, e);
      } else {
        write_evaluation_text(out, task, plan, e);
      }
      return kExitOk;
    }
    const Analysis a = analyze(task, o.analysis);
    if (o.json) {
      write_analysis_json(out, task, a);
    } else {
      write_analysis_text(out, task, a);
    }
    return kExitOk;
  } catch (const UsageError& e) {
    err << "vap-plan: error: " << e.message << "\n(try vap-plan --help)\n";
    return kExitInvalid;
  } catch (const TaskError& e) {
    err << e.what() << "\n";
    return kExitInvalid;
  } catch (const std::exception& e) {
    err << "vap-plan: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace vap::planner
