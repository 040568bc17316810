#include "planner/vap_plan_cli.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cli_errors.hpp"
#include "planner/analysis.hpp"
#include "planner/report.hpp"
#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"
#include "planner/uncertainty.hpp"

namespace vap::planner {

namespace {

constexpr const char* kUsage =
    R"(Usage: vap-plan TASK.yaml [--json] [--eval PLAN] [--exact-limit N] [--no-exact]
                 [--sessions DIR... [--blame all|last] [--soft-errors fail|fold]
                                    [--per-node] [--samples N] [--seed N]]

Plans levels of autonomy for a task file (format vap-task/1; see docs/task-files.md).

Without --eval it prints the VAP+ level table (rows: subtasks, columns:
levels 0..K, where a level is the number of subtasks run autonomously;
A = autonomous, M = manual), the expected cost of each level with the optimum
marked, the VAP levels (subtasks ranked by autonomous success probability),
and the exact optimum over all 2^K plans with the greedy gap.

With --sessions the modules' p and cost are first estimated from recorded
sessions exactly as `vap-stats --into` does (blame rule all unless --blame
says otherwise, soft errors as failures unless --soft-errors fold), and the plans
are made on the estimated task; every VAP+ level (or the --eval plan) gets a
95% interval of its expected cost by Monte Carlo over the estimates'
uncertainty, and each level the share of draws in which it is the cheapest
(docs/uncertainty.md).

Options:
  --json             print one JSON object (format vap-plan/1) instead of text
  --eval PLAN        evaluate one plan instead, PLAN = id=autonomous,id2=manual,...
                     (switchable subtasks not named run manually); with --json
                     prints {"expected_cost", "feasible", "nodes"}
  --exact-limit N    largest number of switchable subtasks for the exact
                     search (default 22, at most 62; time grows as 2^N)
  --no-exact         skip the exact search ("exact": null)
  --sessions DIR...  session folders (or events.jsonl files) to estimate the
                     modules from; every argument up to the next option
  --blame RULE       the estimates' blame rule, all (default) or last, as
                     vap-stats --blame (docs/sessions.md); needs --sessions
  --soft-errors HOW  fail (default) or fold, as vap-stats --soft-errors;
                     needs --sessions
  --per-node         also estimate a module per task graph node where its
                     subtask runs at several, as vap-stats --into --per-node
                     writes them (explicit edge p), and draw each node's p
                     from its own posterior in the intervals; needs --sessions
  --samples N        Monte Carlo draws of the intervals, 100 to 1000000
                     (default 2000; needs --sessions)
  --seed N           seed of the draws, 0 to 2^64-1 (default 1; the same seed
                     gives the same intervals; needs --sessions)
  -h, --help         show this help

Exit codes: 0 success, 2 invalid task file, session path or arguments
(FILE:LINE:COL: error: ...), 1 anything else.
)";

struct Options {
  std::string task;
  bool json = false;
  std::optional<std::string> eval;
  AnalysisOptions analysis;
  std::vector<std::string> sessions;  // empty: plan on the task file's own numbers
  UncertaintyOptions uncertainty;
  StatsOptions stats;  // --blame, --soft-errors
  bool per_node = false;
};

using cli::UsageError;

// A whole number in [min, max] written in decimal digits only.
std::uint64_t whole_number(const std::string& name, const std::string& v, std::uint64_t min, std::uint64_t max,
                           const std::string& range) {
  std::uint64_t n = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
  if (v.empty() || ec != std::errc() || end != v.data() + v.size() || n < min || n > max) {
    throw UsageError{name + " must be a whole number from " + range + ", got '" + v + "'"};
  }
  return n;
}

bool is_option(const std::string& a) { return !a.empty() && a[0] == '-' && a != "-"; }

Options parse_arguments(const std::vector<std::string>& args, bool& help) {
  Options o;
  bool sessions = false, samples = false, seed = false, rules = false;  // rules: --blame, --soft-errors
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
      o.analysis.exact_limit = static_cast<int>(whole_number(a, value("--exact-limit"), 0, 62, "0 to 62"));
    } else if (a == "--sessions") {
      if (sessions) throw UsageError{"--sessions given twice"};
      sessions = true;
      while (i + 1 < args.size() && !is_option(args[i + 1])) o.sessions.push_back(args[++i]);
      if (o.sessions.empty()) throw UsageError{"--sessions needs at least one session folder or events file"};
    } else if (a == "--blame") {
      rules = true;
      const std::string rule = value("--blame");
      if (rule != "all" && rule != "last") throw UsageError{"--blame must be all or last, got '" + rule + "'"};
      o.stats.blame = rule == "all" ? Blame::All : Blame::Last;
    } else if (a == "--soft-errors") {
      rules = true;
      const std::string text = value("--soft-errors");
      const std::optional<SoftErrors> rule = parse_soft_errors(text);
      if (!rule) throw UsageError{"--soft-errors must be fail or fold, got '" + text + "'"};
      o.stats.soft_errors = *rule;
    } else if (a == "--per-node") {
      if (o.per_node) throw UsageError{"--per-node given twice"};
      o.per_node = true;
    } else if (a == "--samples") {
      samples = true;
      o.uncertainty.samples = static_cast<int>(whole_number(a, value("--samples"), 100, 1000000, "100 to 1000000"));
    } else if (a == "--seed") {
      seed = true;
      o.uncertainty.seed = whole_number(a, value("--seed"), 0, UINT64_MAX, "0 to 2^64-1");
    } else if (is_option(a)) {
      throw UsageError{"unknown option '" + a + "'"};
    } else {
      if (!o.task.empty()) throw UsageError{"one task file only (got '" + o.task + "' and '" + a + "')"};
      o.task = a;
    }
  }
  if (!help && o.task.empty()) throw UsageError{"no task file given"};
  if ((samples || seed || rules) && !sessions) {
    throw UsageError{"--samples, --seed, --blame and --soft-errors need --sessions"};
  }
  if (o.per_node && !sessions) throw UsageError{"--per-node needs --sessions"};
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

// The task with p and cost estimated from sessions, as `vap-stats --into`
// makes it, and the estimates themselves (those the task has a module for).
struct Estimated {
  Task task;
  std::vector<ModuleEstimate> evidence;
  std::vector<NodeEstimate> node_evidence;  // --per-node
  int trials = 0;
  std::size_t sessions = 0;
};

Estimated estimate_from_sessions(const Options& o, std::ostream& err) {
  const std::string text = read_task_text(o.task);
  const Task task = parse_task(text, o.task);
  const SessionData data = read_sessions(o.sessions);
  for (const SessionWarning& w : data.warnings) err << w.text() << "\n";
  const StatsReport report = compute_stats(data, o.stats, &task);
  if (report.all.trials == 0) err << "vap-plan: warning: the sessions hold no counted trial: nothing is estimated\n";
  std::vector<NodeEstimate> nodes;
  if (o.per_node) nodes = estimate_nodes(trial_pointers(data), o.stats.blame, task, o.stats.soft_errors);
  const IntoResult into = write_estimates_into(text, task, report.all.modules, "", nodes);
  for (const auto& m : into.unknown) {
    err << "vap-plan: warning: " << o.task << " has no '" << m.first << "' " << to_string(m.second)
        << " module: its estimate is not used\n";
  }
  for (const std::string& w : into.warnings) err << "vap-plan: warning: " << w << "\n";
  Estimated e{parse_task(into.text, o.task), {}, std::move(nodes), report.all.trials, data.files.size()};
  for (const ModuleEstimate& m : report.all.modules) {
    const int s = task.subtask_index(m.subtask);
    if (s >= 0 && task.subtasks[s].module(m.mode)) e.evidence.push_back(m);
  }
  return e;
}

// A cost as the tables print it ("infeasible" when not finite).
std::string cost_cell(double value) {
  if (!std::isfinite(value)) return "infeasible";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f", value);
  return buffer;
}

std::string interval_text(const CostInterval& c) {
  if (!std::isfinite(c.low)) return "infeasible";
  return "[" + cost_cell(c.low) + ", " + cost_cell(c.high) + "]";
}

void write_uncertainty_heading(std::ostream& out, const Options& o, const Estimated& e) {
  out << "\nEstimated from " << e.trials << " trials of " << e.sessions << (e.sessions == 1 ? " session" : " sessions")
      << " (" << e.evidence.size() << " modules"
      << (o.per_node ? ", " + std::to_string(e.node_evidence.size()) + " per node" : std::string()) << "); "
      << o.uncertainty.level * 100 << "% intervals from " << o.uncertainty.samples << " draws, seed "
      << o.uncertainty.seed << "\n";
}

// [low, high], an infinite end as null.
nlohmann::ordered_json interval_json(const CostInterval& c) {
  auto bound = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
  return nlohmann::ordered_json::array({bound(c.low), bound(c.high)});
}

// The vap-plan/1 object `written`, extended by `add` and with the draw settings.
void write_json_with(std::ostream& out, const std::string& written, const Options& o, const Estimated& e,
                     const std::function<void(nlohmann::ordered_json&)>& add) {
  auto j = nlohmann::ordered_json::parse(written);
  add(j);
  j["uncertainty"] = {{"trials", e.trials},
                      {"sessions", e.sessions},
                      {"samples", o.uncertainty.samples},
                      {"seed", o.uncertainty.seed},
                      {"level", o.uncertainty.level}};
  out << j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << "\n";
}

void note_fixed_costs(std::ostream& err, const CostInterval& c) {
  if (c.fixed_cost > 0) err << "vap-plan: note: " << c.fixed_cost << " modules ran once: their cost is not varied\n";
}

void run_eval_with_sessions(const Options& o, const Estimated& e, std::ostream& out, std::ostream& err) {
  const Plan plan = parse_plan(e.task, *o.eval);
  const Evaluation ev = evaluate_plan(e.task, plan);
  const CostInterval c = predicted_cost_interval(e.task, plan, e.evidence, o.uncertainty, e.node_evidence);
  note_fixed_costs(err, c);
  if (!o.json) {
    write_evaluation_text(out, e.task, plan, ev);
    write_uncertainty_heading(out, o, e);
    out << "Interval of the expected cost: " << interval_text(c) << " (" << c.infeasible << " infeasible draws)\n";
    return;
  }
  std::ostringstream written;
  write_evaluation_json(written, e.task, ev);
  write_json_with(out, written.str(), o, e, [&](nlohmann::ordered_json& j) {
    j["ci"] = interval_json(c);
    j["infeasible_draws"] = c.infeasible;
  });
}

void run_levels_with_sessions(const Options& o, const Estimated& e, std::ostream& out, std::ostream& err) {
  const Analysis a = analyze(e.task, o.analysis);
  std::vector<Plan> plans;
  for (const VapPlusLevel& l : a.vap_plus.levels) plans.push_back(plan_with_autonomous(e.task, l.autonomous));
  const std::vector<CostInterval> ci =
      predicted_cost_intervals(e.task, plans, e.evidence, o.uncertainty, e.node_evidence);
  if (!ci.empty()) note_fixed_costs(err, ci[0]);
  if (!o.json) {
    write_analysis_text(out, e.task, a);
    write_uncertainty_heading(out, o, e);
    out << "Level  Expected cost  95% interval              P(optimal)\n";
    for (std::size_t i = 0; i < ci.size(); ++i) {
      char row[160];
      std::snprintf(row, sizeof row, "%5d  %13s  %-24s  %.3f\n", a.vap_plus.levels[i].level,
                    cost_cell(ci[i].point).c_str(), interval_text(ci[i]).c_str(), ci[i].p_best);
      out << row;
    }
    return;
  }
  std::ostringstream written;
  write_analysis_json(written, e.task, a);
  write_json_with(out, written.str(), o, e, [&](nlohmann::ordered_json& j) {
    auto& levels = j["vap_plus"]["levels"];
    for (std::size_t i = 0; i < ci.size(); ++i) {
      levels[i]["ci"] = interval_json(ci[i]);
      levels[i]["p_optimal"] = ci[i].p_best;
    }
  });
}

}  // namespace

int run_vap_plan(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  return cli::run_reporting_errors("vap-plan", err, [&]() -> int {
    bool help = false;
    const Options o = parse_arguments(args, help);
    if (help) {
      out << kUsage;
      return kExitOk;
    }
    if (!o.sessions.empty()) {
      const Estimated e = estimate_from_sessions(o, err);
      if (o.eval) {
        run_eval_with_sessions(o, e, out, err);
      } else {
        run_levels_with_sessions(o, e, out, err);
      }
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
  });
}

}  // namespace vap::planner
