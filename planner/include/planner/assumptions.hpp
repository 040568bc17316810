// Tests of the planning model's assumptions on recorded trials
// (docs/uncertainty.md): a module's success should not depend on the mode of
// the module that ran before it (Fisher's exact test per module), a retry
// after a hard fault should succeed as often as a first try (the expected
// cost treats every attempt as a fresh draw), it should succeed as often at
// every node of the graph where its subtask runs, and its failures should be of
// the kind the task file models (soft errors retried in place, hard faults
// through the failure transition).
#pragma once

#include <string>
#include <vector>

#include "planner/session_stats.hpp"
#include "planner/task.hpp"

namespace vap::planner {

// Two-sided Fisher's exact test of the 2x2 table [[a, b], [c, d]]: the
// probability, under independence with the margins fixed, of a table at most
// as likely as this one.
double fisher_exact_two_sided(int a, int b, int c, int d);

struct ModeContextTest {
  std::string subtask;
  Mode mode = Mode::Manual;
  // Executions of this module after a manual / an autonomous module in the
  // same trial (the first module of a trial, or after a reset, is not counted).
  int after_manual_success = 0, after_manual_failure = 0;
  int after_autonomous_success = 0, after_autonomous_failure = 0;
  bool testable = false;  // both contexts were seen
  double p_value = 1.0;   // Fisher's exact, two-sided; 1 when not testable
  bool violated = false;  // testable and p_value < alpha
};

// Attempt independence: the runs of a module in a trial before any hard
// fault of that module ("first tries") against the runs after one
// ("retries", reached again after the reset). A world that fails the same
// way every time (the same scene, the same mistake) makes retries fail far
// more often, and the model's expected cost then underestimates such trials.
struct RetryTest {
  std::string subtask;
  Mode mode = Mode::Manual;
  int first_success = 0, first_failure = 0;
  int retry_success = 0, retry_failure = 0;
  bool testable = false;  // both kinds were seen
  double p_value = 1.0;   // Fisher's exact, two-sided; 1 when not testable
  bool violated = false;  // testable and p_value < alpha
};

// Node independence: a subtask that runs at several nodes of the task graph
// (before or after another subtask, on different branches) has one p per
// module in the model. Its runs at each node, split into success and failure.
struct NodeCount {
  std::string node;
  int success = 0, failure = 0;
};

struct NodeTest {
  std::string subtask;
  Mode mode = Mode::Manual;
  std::vector<NodeCount> nodes;  // the subtask's nodes, task order (only subtasks at two or more nodes)
  bool testable = false;         // two or more nodes have runs
  // Two nodes: Fisher's exact, two-sided. More: each node against the others
  // pooled, the smallest p-value times the number of nodes with runs
  // (Bonferroni), at most 1. 1 when not testable.
  double p_value = 1.0;
  bool violated = false;  // testable and p_value < alpha
};

struct FailureModelCheck {
  std::string subtask;
  Mode mode = Mode::Manual;
  int soft_errors = 0;  // left as failures (under SoftErrors::Fold: those no retry followed)
  int folded = 0;       // folded into the retry after them (SoftErrors::Fold only)
  int hard_faults = 0;
  bool violated = false;
  std::string message;  // what does not match the task file, "" when it matches
};

struct AssumptionReport {
  std::vector<ModeContextTest> mode_context;  // task order, autonomous before manual
  std::vector<RetryTest> retries;             // the same order
  std::vector<NodeTest> nodes;                // the same order, subtasks at two or more nodes only
  std::vector<FailureModelCheck> failure_model;
  // Modules that break an assumption, as "subtask (mode): why".
  std::vector<std::string> violations() const;
};

// `soft_errors` as in estimate(): under Fold each test counts a soft error and
// the retry after it as one execution, as the estimates do.
AssumptionReport check_assumptions(const Task& task, const std::vector<const TrialRecord*>& trials,
                                   SoftErrors soft_errors = SoftErrors::Fail, double alpha = 0.05);

}  // namespace vap::planner
