#include "planner/assumptions.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

namespace vap::planner {

namespace {

// log of the hypergeometric probability of the table [[a, b], [c, d]] with its margins fixed.
double log_table_probability(int a, int b, int c, int d) {
  auto lf = [](int k) { return std::lgamma(k + 1.0); };
  return lf(a + b) + lf(c + d) + lf(a + c) + lf(b + d) - lf(a) - lf(b) - lf(c) - lf(d) - lf(a + b + c + d);
}

// The context of each run of a trial: the mode of the latest run of another
// subtask since the trial began or since the last hard fault (whose failure
// transition resets the attempt). A soft-error retry keeps the context of the
// attempt it repeats. nullopt: no context (first module, or after a reset).
std::vector<std::optional<Mode>> run_contexts(const TrialRecord& trial) {
  std::vector<std::optional<Mode>> out;
  std::optional<Mode> before;
  const ModuleRun* last = nullptr;
  for (const ModuleRun& run : trial.runs) {
    if (last && last->subtask != run.subtask) before = last->mode;
    out.push_back(before);
    if (run.outcome == ModuleOutcome::HardFault) {
      before.reset();
      last = nullptr;
    } else {
      last = &run;
    }
  }
  return out;
}

// The modules of the task in task order, autonomous before manual.
std::vector<std::pair<int, Mode>> task_modules(const Task& task) {
  std::vector<std::pair<int, Mode>> out;
  for (int s = 0; s < static_cast<int>(task.subtasks.size()); ++s) {
    for (Mode m : {Mode::Autonomous, Mode::Manual}) {
      if (task.subtasks[s].module(m)) out.emplace_back(s, m);
    }
  }
  return out;
}

std::vector<ModeContextTest> mode_context_tests(const Task& task, const std::vector<const TrialRecord*>& trials,
                                                double alpha) {
  std::vector<ModeContextTest> out;
  const auto modules = task_modules(task);
  for (const auto& [s, mode] : modules) {
    ModeContextTest t;
    t.subtask = task.subtasks[s].id;
    t.mode = mode;
    out.push_back(t);
  }
  for (const TrialRecord* trial : trials) {
    if (trial->outcome == TrialOutcome::Aborted) continue;
    const auto contexts = run_contexts(*trial);
    for (std::size_t i = 0; i < trial->runs.size(); ++i) {
      const ModuleRun& run = trial->runs[i];
      const auto it = std::find_if(out.begin(), out.end(), [&](const ModeContextTest& t) {
        return t.subtask == run.subtask && t.mode == run.mode;
      });
      if (it == out.end() || !contexts[i]) continue;
      // The module's own outcome: a context effect is about this execution.
      const bool success = run.outcome == ModuleOutcome::Success;
      if (*contexts[i] == Mode::Manual) {
        ++(success ? it->after_manual_success : it->after_manual_failure);
      } else {
        ++(success ? it->after_autonomous_success : it->after_autonomous_failure);
      }
    }
  }
  for (ModeContextTest& t : out) {
    t.testable = t.after_manual_success + t.after_manual_failure > 0 &&
                 t.after_autonomous_success + t.after_autonomous_failure > 0;
    if (!t.testable) continue;
    t.p_value = fisher_exact_two_sided(t.after_manual_success, t.after_manual_failure, t.after_autonomous_success,
                                       t.after_autonomous_failure);
    t.violated = t.p_value < alpha;
  }
  return out;
}

std::vector<RetryTest> retry_tests(const Task& task, const std::vector<const TrialRecord*>& trials, double alpha) {
  std::vector<RetryTest> out;
  for (const auto& [s, mode] : task_modules(task)) {
    RetryTest t;
    t.subtask = task.subtasks[s].id;
    t.mode = mode;
    for (const TrialRecord* trial : trials) {
      if (trial->outcome == TrialOutcome::Aborted) continue;
      bool faulted = false;  // this module hard-faulted earlier in the trial
      for (const ModuleRun& run : trial->runs) {
        if (run.subtask != t.subtask || run.mode != mode) continue;
        const bool success = run.outcome == ModuleOutcome::Success;
        if (faulted) {
          ++(success ? t.retry_success : t.retry_failure);
        } else {
          ++(success ? t.first_success : t.first_failure);
        }
        faulted = faulted || run.outcome == ModuleOutcome::HardFault;
      }
    }
    t.testable = t.first_success + t.first_failure > 0 && t.retry_success + t.retry_failure > 0;
    if (t.testable) {
      t.p_value = fisher_exact_two_sided(t.first_success, t.first_failure, t.retry_success, t.retry_failure);
      t.violated = t.p_value < alpha;
    }
    out.push_back(t);
  }
  return out;
}

// The nodes of the task that run subtask `s`, in task order.
std::vector<NodeCount> nodes_of(const Task& task, int s) {
  std::vector<NodeCount> out;
  for (const Node& n : task.nodes) {
    if (n.subtask == s) out.push_back({n.id, 0, 0});
  }
  return out;
}

// Fisher's test of each node against the others pooled; with two nodes the
// one 2x2 table. Nodes without runs take no part.
double node_p_value(const std::vector<NodeCount>& nodes) {
  std::vector<const NodeCount*> seen;
  int success = 0, failure = 0;
  for (const NodeCount& n : nodes) {
    if (n.success + n.failure == 0) continue;
    seen.push_back(&n);
    success += n.success;
    failure += n.failure;
  }
  double smallest = 1.0;
  for (const NodeCount* n : seen) {
    smallest = std::min(smallest, fisher_exact_two_sided(n->success, n->failure, success - n->success,
                                                         failure - n->failure));
  }
  // Two nodes give the same table twice: no correction.
  const double tests = seen.size() == 2 ? 1.0 : static_cast<double>(seen.size());
  return std::min(1.0, smallest * tests);
}

std::vector<NodeTest> node_tests(const Task& task, const std::vector<const TrialRecord*>& trials, double alpha) {
  std::vector<NodeTest> out;
  for (const auto& [s, mode] : task_modules(task)) {
    NodeTest t;
    t.subtask = task.subtasks[s].id;
    t.mode = mode;
    t.nodes = nodes_of(task, s);
    if (t.nodes.size() < 2) continue;
    for (const TrialRecord* trial : trials) {
      if (trial->outcome == TrialOutcome::Aborted) continue;
      for (const ModuleRun& run : trial->runs) {
        if (run.subtask != t.subtask || run.mode != mode) continue;
        const auto it = std::find_if(t.nodes.begin(), t.nodes.end(),
                                     [&](const NodeCount& n) { return n.node == run.node; });
        if (it == t.nodes.end()) continue;  // recorded without a node of this task
        ++(run.outcome == ModuleOutcome::Success ? it->success : it->failure);
      }
    }
    t.testable = std::count_if(t.nodes.begin(), t.nodes.end(),
                               [](const NodeCount& n) { return n.success + n.failure > 0; }) >= 2;
    if (t.testable) {
      t.p_value = node_p_value(t.nodes);
      t.violated = t.p_value < alpha;
    }
    out.push_back(t);
  }
  return out;
}

// How the task models a module's failures: does some group retry it in place
// (the soft-error model), and does some group send it elsewhere or end the
// trial (the hard-fault model)?
struct FailureKinds {
  bool in_place = false;
  bool elsewhere = false;
};

FailureKinds modelled_failures(const Task& task, int subtask, Mode mode) {
  FailureKinds k;
  for (int n = 0; n < static_cast<int>(task.nodes.size()); ++n) {
    if (task.nodes[n].subtask != subtask) continue;
    for (const Group& g : task.nodes[n].groups) {
      (g.on_failure[index_of(mode)].goto_node == n ? k.in_place : k.elsewhere) = true;
    }
  }
  return k;
}

// `folded`: the same trials with soft errors folded into their retries
// (SoftErrors::Fold), or `trials` itself under SoftErrors::Fail. A folded soft
// error is time spent in the module, not a failure the task must model.
std::vector<FailureModelCheck> failure_model_checks(const Task& task, const std::vector<const TrialRecord*>& trials,
                                                    const std::vector<const TrialRecord*>& folded) {
  std::vector<FailureModelCheck> out;
  for (const auto& [s, mode] : task_modules(task)) {
    FailureModelCheck c;
    c.subtask = task.subtasks[s].id;
    c.mode = mode;
    auto count = [&](const std::vector<const TrialRecord*>& of, ModuleOutcome outcome) {
      int n = 0;
      for (const TrialRecord* trial : of) {
        if (trial->outcome == TrialOutcome::Aborted) continue;
        for (const ModuleRun& run : trial->runs) n += run.subtask == c.subtask && run.mode == mode && run.outcome == outcome;
      }
      return n;
    };
    c.soft_errors = count(folded, ModuleOutcome::SoftError);
    c.folded = count(trials, ModuleOutcome::SoftError) - c.soft_errors;
    c.hard_faults = count(folded, ModuleOutcome::HardFault);
    const FailureKinds k = modelled_failures(task, s, mode);
    if (c.soft_errors > 0 && !k.in_place) {
      c.message = std::to_string(c.soft_errors) +
                  " soft errors (retried in place) recorded, but the task file models its failures only as hard "
                  "faults (no on_failure goes back to its own node)";
    } else if (c.hard_faults > 0 && !k.elsewhere) {
      c.message = std::to_string(c.hard_faults) +
                  " hard faults recorded, but the task file models its failures only as soft errors (every "
                  "on_failure retries it at its own node)";
    }
    c.violated = !c.message.empty();
    out.push_back(c);
  }
  return out;
}

}  // namespace

double fisher_exact_two_sided(int a, int b, int c, int d) {
  if (a < 0 || b < 0 || c < 0 || d < 0) throw std::invalid_argument("fisher_exact_two_sided: a negative count");
  const int row1 = a + b, col1 = a + c, n = a + b + c + d;
  const double observed = log_table_probability(a, b, c, d);
  // Tables "at most as likely" within a relative tolerance, so that tables
  // of equal probability are not split by rounding (as R's fisher.test does).
  const double threshold = observed + 1e-7;
  double p = 0.0;
  for (int x = std::max(0, row1 + col1 - n); x <= std::min(row1, col1); ++x) {
    const double lp = log_table_probability(x, row1 - x, col1 - x, n - row1 - col1 + x);
    if (lp <= threshold) p += std::exp(lp);
  }
  return std::min(1.0, p);
}

std::vector<std::string> AssumptionReport::violations() const {
  std::vector<std::string> out;
  for (const ModeContextTest& t : mode_context) {
    if (!t.violated) continue;
    char p[32];
    std::snprintf(p, sizeof p, "%.3g", t.p_value);
    out.push_back(t.subtask + " (" + to_string(t.mode) +
                  "): success depends on the mode before it (Fisher's exact p = " + p + "; after manual " +
                  std::to_string(t.after_manual_success) + "/" +
                  std::to_string(t.after_manual_success + t.after_manual_failure) + ", after autonomous " +
                  std::to_string(t.after_autonomous_success) + "/" +
                  std::to_string(t.after_autonomous_success + t.after_autonomous_failure) + " succeeded)");
  }
  for (const RetryTest& t : retries) {
    if (!t.violated) continue;
    char p[32];
    std::snprintf(p, sizeof p, "%.3g", t.p_value);
    const int first = t.first_success + t.first_failure, retry = t.retry_success + t.retry_failure;
    const bool worse = t.retry_success * first < t.first_success * retry;
    out.push_back(t.subtask + " (" + to_string(t.mode) + "): retries after a hard fault succeed " +
                  (worse ? "less" : "more") + " often than first tries (Fisher's exact p = " + p + "; first tries " +
                  std::to_string(t.first_success) + "/" + std::to_string(first) + ", retries " +
                  std::to_string(t.retry_success) + "/" + std::to_string(retry) + " succeeded)");
  }
  for (const NodeTest& t : nodes) {
    if (!t.violated) continue;
    char p[32];
    std::snprintf(p, sizeof p, "%.3g", t.p_value);
    std::string counts;
    for (const NodeCount& n : t.nodes) {
      counts += (counts.empty() ? "" : ", ") + n.node + " " + std::to_string(n.success) + "/" +
                std::to_string(n.success + n.failure);
    }
    out.push_back(t.subtask + " (" + to_string(t.mode) + "): success depends on the node it runs at (Fisher's exact p = " +
                  p + "; " + counts + " succeeded)");
  }
  for (const FailureModelCheck& c : failure_model) {
    if (c.violated) out.push_back(c.subtask + " (" + to_string(c.mode) + "): " + c.message);
  }
  return out;
}

AssumptionReport check_assumptions(const Task& task, const std::vector<const TrialRecord*>& trials,
                                   SoftErrors soft_errors, double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0)) throw std::invalid_argument("check_assumptions: alpha must be inside (0, 1)");
  // Under Fold every test sees the executions the estimates count.
  std::vector<TrialRecord> folded_trials;
  std::vector<const TrialRecord*> folded = trials;
  if (soft_errors == SoftErrors::Fold) {
    for (const TrialRecord* t : trials) {
      folded_trials.push_back(*t);
      folded_trials.back().runs = fold_soft_errors(t->runs);
    }
    for (std::size_t i = 0; i < trials.size(); ++i) folded[i] = &folded_trials[i];
  }
  AssumptionReport r;
  r.mode_context = mode_context_tests(task, folded, alpha);
  r.retries = retry_tests(task, folded, alpha);
  r.nodes = node_tests(task, folded, alpha);
  r.failure_model = failure_model_checks(task, trials, folded);
  return r;
}

}  // namespace vap::planner
