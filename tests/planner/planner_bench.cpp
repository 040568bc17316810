// Planner benchmarks (the planner table of README.md "Performance and
// fuzzing"). Prints numbers; asserts none.
//
//   build/tests/planner/planner_bench [--quick]
//
// One thread. Each case repeats until it has run for a while and reports the
// time per operation.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "planner/analysis.hpp"
#include "planner/evaluator.hpp"
#include "planner/task_loader.hpp"
#include "planner/uncertainty.hpp"
#include "bench_timer.hpp"
#include "random_task.hpp"

using namespace vap::planner;
using vap::bench::Clock;
using vap::bench::seconds_since;

namespace {

std::string human(double seconds) {
  char buffer[64];
  if (seconds < 1e-6) {
    std::snprintf(buffer, sizeof buffer, "%.0f ns", seconds * 1e9);
  } else if (seconds < 1e-3) {
    std::snprintf(buffer, sizeof buffer, "%.2f us", seconds * 1e6);
  } else if (seconds < 1.0) {
    std::snprintf(buffer, sizeof buffer, "%.2f ms", seconds * 1e3);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.2f s", seconds);
  }
  return buffer;
}

// A sequential task at scale: `k` switchable subtasks, each run at `width`
// parallel nodes of its layer (the strategies of thesis fig. 6.2, widened).
// Every node offers one to three groups into the next layer (models I, II,
// III) and some groups depend on the previous subtask's mode. A failure ends
// the trial at a failure cost (thesis eq. 3.8); with `retries`, a manual
// failure is retried instead (a one-node failure loop).
Task layered_task(int k, int width, std::uint64_t seed, bool retries) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Task t;
  t.name = "layered-" + std::to_string(k);
  t.cost_unit = "s";
  for (int i = 0; i < k; ++i) {
    Subtask s;
    s.id = "s" + std::to_string(i);
    s.name = s.id;
    s.modules[0] = Module{0.5 + 0.5 * u(rng), 1.0 + 10.0 * u(rng)};
    s.modules[1] = Module{0.5 + 0.5 * u(rng), 1.0 + 10.0 * u(rng)};
    t.subtasks.push_back(s);
  }
  auto node_id = [&](int layer, int j) { return layer * width + j + 1; };  // 0 is S
  const int count = k * width + 2;
  t.nodes.resize(count);
  t.start = 0;
  t.goal = count - 1;
  t.nodes[0].id = "S";
  t.nodes[t.goal].id = "G";
  for (int j = 0; j < width; ++j) {
    Group g;
    g.edges.push_back(Edge{node_id(0, j), 1.0, {0, 0}, {}});
    t.nodes[0].groups.push_back(g);
  }
  for (int layer = 0; layer < k; ++layer) {
    for (int j = 0; j < width; ++j) {
      const int n = node_id(layer, j);
      Node& node = t.nodes[n];
      node.id = "n" + std::to_string(layer) + "_" + std::to_string(j);
      node.subtask = layer;
      const int groups = 1 + static_cast<int>(u(rng) * 3);
      for (int g = 0; g < groups; ++g) {
        Group group;
        const int edges = layer + 1 == k ? 1 : 1 + static_cast<int>(u(rng) * 2);
        for (int e = 0; e < edges; ++e) {
          const int to = layer + 1 == k ? t.goal : node_id(layer + 1, static_cast<int>(u(rng) * width));
          group.edges.push_back(Edge{to, 1.0 / edges, {0, 0}, {}});
        }
        group.on_failure[0] = FailureTransition{2.0 * u(rng), kNoNode};
        group.on_failure[1] = FailureTransition{1.0 * u(rng), retries ? n : kNoNode};
        if (g > 0 && layer > 0) group.when.push_back(Condition{layer - 1, g % 2 ? Mode::Autonomous : Mode::Manual});
        node.groups.push_back(group);
      }
    }
  }
  return t;
}

void report(const char* what, double seconds, const char* budget) {
  std::printf("%-62s %12s   (budget %s)\n", what, human(seconds).c_str(), budget);
}

// The Monte Carlo interval of every VAP+ level of a bundled task, with
// evidence of 15 runs and 3 failures for each module (costs spread by 30%).
void bench_intervals(const std::string& name, double min_seconds) {
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/" + name + ".yaml");
  std::vector<ModuleEstimate> evidence;
  for (const Subtask& s : task.subtasks) {
    for (Mode m : {Mode::Autonomous, Mode::Manual}) {
      if (!s.module(m)) continue;
      ModuleEstimate e;
      e.subtask = s.id;
      e.mode = m;
      e.n = 15;
      e.failures = 3;
      e.cost = s.module(m)->cost;
      e.cost_sd = 0.3 * e.cost;
      evidence.push_back(e);
    }
  }
  Evaluator evaluator(task);
  std::vector<Plan> plans;
  for (const VapPlusLevel& l : vap_plus(task, evaluator).levels)
    plans.push_back(plan_with_autonomous(task, l.autonomous));
  UncertaintyOptions options;  // 2000 draws
  const double s =
      vap::bench::seconds_per_call([&] { predicted_cost_intervals(task, plans, evidence, options); }, min_seconds);
  char line[160];
  std::snprintf(line, sizeof line, "intervals of %zu levels, %d draws: %s (%.0f draws/s)", plans.size(),
                options.samples, name.c_str(), options.samples / s);
  report(line, s, "-");
  const double one = vap::bench::seconds_per_call(
      [&] { predicted_cost_interval(task, plans.front(), evidence, options); }, min_seconds);
  std::snprintf(line, sizeof line, "interval of one plan, %d draws: %s (%.0f draws/s)", options.samples, name.c_str(),
                options.samples / one);
  report(line, one, "-");
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const double min_seconds = quick ? 0.05 : 0.5;

  std::printf("Planner benchmark, one thread%s\n\n", quick ? " (quick)" : "");
  const std::vector<std::string> examples = {"bin-picking-uncluttered-trial3", "disinfection-average"};
  for (const std::string& name : examples) {
    const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/" + name + ".yaml");
    Evaluator evaluator(task);
    const Plan plan = all_manual_plan(task);
    char line[160];
    std::snprintf(line, sizeof line, "evaluate one plan: %s (%zu nodes)", name.c_str(), task.nodes.size());
    report(line, vap::bench::seconds_per_call([&] { evaluator.evaluate(plan); }, min_seconds), "2 us");
    std::snprintf(line, sizeof line, "whole analysis (VAP, VAP+, exact): %s", name.c_str());
    report(line, vap::bench::seconds_per_call([&] { analyze(task, {}); }, min_seconds), "1 ms");
    bench_intervals(name, min_seconds);
  }

  {
    const Task task = layered_task(20, 3, 7, true);
    Evaluator evaluator(task);
    ExactOptimum exact;
    const auto t0 = Clock::now();
    exact = exact_optimum(task, evaluator);
    const double s = seconds_since(t0);
    char line[160];
    std::snprintf(line, sizeof line, "exact optimum, 20 switchable subtasks (%zu nodes, %llu plans)", task.nodes.size(),
                  static_cast<unsigned long long>(exact.plans_evaluated));
    report(line, s, "5 s");
  }
  {
    testing::RandomTaskOptions options;
    options.subtasks = 20;
    options.fixed_subtasks = 2;
    options.nodes_per_subtask = 3;
    const Task task = testing::random_task(11, options);
    Evaluator evaluator(task);
    const auto t0 = Clock::now();
    const ExactOptimum exact = exact_optimum(task, evaluator);
    char line[160];
    std::snprintf(line, sizeof line, "exact optimum, 20 switchable, random graph with loops (%zu nodes)",
                  task.nodes.size());
    report(line, seconds_since(t0), "5 s");
    (void)exact;
  }

  for (bool retries : {false, true}) {
    std::printf("\nVAP+ greedy levels, layered graph of width 5, %s:\n",
                retries ? "manual failures retried (changes reach S undiminished)"
                        : "failures end the trial (changes shrink on the way up)");
    for (int k : {10, 100, 1000}) {
      const Task task = layered_task(k, 5, 3, retries);
      Evaluator evaluator(task);
      const auto t0 = Clock::now();
      const VapPlus result = vap_plus(task, evaluator);
      const double s = seconds_since(t0);
      char line[160];
      std::snprintf(line, sizeof line, "VAP+ greedy, %d switchable subtasks (%zu nodes), optimum level %d", k,
                    task.nodes.size(), result.optimal_level);
      report(line, s, k == 1000 ? "2 s" : "-");
    }
  }
  return 0;
}
