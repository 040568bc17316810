#include "planner/uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "planner/evaluator.hpp"

namespace vap::planner {

namespace {

// One module whose values are drawn, resolved against the task.
struct Uncertain {
  int subtask = -1;
  Mode mode = Mode::Manual;
  double alpha = 1.0, beta = 1.0;  // of the Beta posterior of p
  double cost = 0.0;               // mean cost
  double cost_se = 0.0;            // standard error of the mean cost; 0: held fixed
};

// Explicit edge p that follow a drawn p: each explicit group of the node
// as the fractions of the point p its edges take for the mode, so that a
// draw gives edge p = fraction x drawn p. The drawn p is the node estimate's
// own (module < 0) or, at a node without evidence for the mode, the module's
// (write_estimates_into wrote the module's point p there).
struct UncertainNode {
  int node = -1;
  Mode mode = Mode::Manual;
  double alpha = 1.0, beta = 1.0;                                   // of the Beta posterior of p (node evidence)
  int module = -1;                                                  // index of the Uncertain module followed, or -1
  std::vector<std::pair<std::size_t, std::vector<double>>> groups;  // group index, fraction per edge
};

std::string module_label(const ModuleEstimate& e) { return "'" + e.subtask + "' " + to_string(e.mode); }

void check_counts(const std::string& label, int n, int failures) {
  if (n < 1 || failures < 0 || failures > n) {
    throw std::invalid_argument("uncertainty: " + label + " has " + std::to_string(failures) + " failures in " +
                                std::to_string(n) + " runs");
  }
}

void check_options(const UncertaintyOptions& options) {
  if (options.samples < 100) {
    throw std::invalid_argument("uncertainty: samples must be at least 100, got " + std::to_string(options.samples));
  }
  if (!(options.level > 0.0 && options.level < 1.0)) {
    throw std::invalid_argument("uncertainty: level must be inside (0, 1), got " + std::to_string(options.level));
  }
}

void check_plan(const Task& task, const Plan& plan) {
  if (plan.size() != task.subtasks.size()) {
    throw std::invalid_argument("uncertainty: the plan has " + std::to_string(plan.size()) + " modes, the task " +
                                std::to_string(task.subtasks.size()) + " subtasks");
  }
  for (std::size_t s = 0; s < plan.size(); ++s) {
    if (!task.subtasks[s].module(plan[s])) {
      throw std::invalid_argument("uncertainty: the plan runs '" + task.subtasks[s].id + "' " + to_string(plan[s]) +
                                  ", which the task does not have");
    }
  }
}

// The evidence as draws over the task's modules; `point` gets the point estimates.
std::vector<Uncertain> resolve(const Task& task, const std::vector<ModuleEstimate>& evidence, Task& point) {
  std::vector<Uncertain> out;
  for (const ModuleEstimate& e : evidence) {
    const int s = task.subtask_index(e.subtask);
    if (s < 0) throw std::invalid_argument("uncertainty: the task has no subtask '" + e.subtask + "'");
    if (!task.subtasks[s].module(e.mode)) {
      throw std::invalid_argument("uncertainty: the task has no " + module_label(e) + " module");
    }
    for (const Uncertain& u : out) {
      if (u.subtask == s && u.mode == e.mode) throw std::invalid_argument("uncertainty: " + module_label(e) + " twice");
    }
    check_counts(module_label(e), e.n, e.failures);
    if (!std::isfinite(e.cost) || e.cost < 0.0 || e.cost_sd < 0.0 || std::isinf(e.cost_sd)) {
      throw std::invalid_argument("uncertainty: " + module_label(e) + " has an invalid cost or cost SD");
    }
    Uncertain u;
    u.subtask = s;
    u.mode = e.mode;
    u.alpha = e.n - e.failures + 1.0;  // the uniform prior Beta(1, 1)
    u.beta = e.failures + 1.0;
    u.cost = e.cost;
    // n = 1 (or any NaN SD): no spread is known, the cost stays at its value.
    u.cost_se = e.n >= 2 && std::isfinite(e.cost_sd) ? e.cost_sd / std::sqrt(static_cast<double>(e.n)) : 0.0;
    out.push_back(u);
    point.subtasks[s].modules[index_of(e.mode)] = Module{1.0 - static_cast<double>(e.failures) / e.n, e.cost};
  }
  return out;
}

// The explicit groups of a node whose edges for `mode` sum to `point` (a
// share of it each, as write_estimates_into writes them), as the fraction of
// the point each edge takes. Groups that sum to anything else are the task
// author's own transition model and are not drawn.
std::vector<std::pair<std::size_t, std::vector<double>>> following_groups(const Node& node, Mode mode, double point) {
  std::vector<std::pair<std::size_t, std::vector<double>>> out;
  for (std::size_t g = 0; g < node.groups.size(); ++g) {
    const Group& group = node.groups[g];
    if (!group.explicit_p) continue;  // it follows the module's p, drawn with the module evidence
    double sum = 0.0;
    for (const Edge& edge : group.edges) sum += edge.p[index_of(mode)];
    if (std::abs(sum - point) > 1e-9 * std::max(1.0, point)) continue;
    std::vector<double> fractions;
    for (const Edge& edge : group.edges) {
      // At a point of 0 every edge holds 0 and the split is unknown: equal shares.
      const double equal = 1.0 / static_cast<double>(group.edges.size());
      fractions.push_back(point > 0.0 ? edge.p[index_of(mode)] / point : equal);
    }
    out.emplace_back(g, std::move(fractions));
  }
  return out;
}

// The node evidence as draws over the task's nodes.
std::vector<UncertainNode> resolve_nodes(const Task& task, const std::vector<NodeEstimate>& node_evidence) {
  std::vector<UncertainNode> out;
  for (const NodeEstimate& e : node_evidence) {
    const std::string label = "node '" + e.node + "' " + to_string(e.mode);
    const int k = task.node_index(e.node);
    if (k < 0) throw std::invalid_argument("uncertainty: the task has no node '" + e.node + "'");
    const Node& node = task.nodes[static_cast<std::size_t>(k)];
    if (node.subtask < 0 || task.subtasks[static_cast<std::size_t>(node.subtask)].id != e.subtask) {
      throw std::invalid_argument("uncertainty: node '" + e.node + "' does not run subtask '" + e.subtask + "'");
    }
    if (!task.subtasks[static_cast<std::size_t>(node.subtask)].module(e.mode)) {
      throw std::invalid_argument("uncertainty: the task has no '" + e.subtask + "' " + to_string(e.mode) + " module");
    }
    for (const UncertainNode& u : out) {
      if (u.node == k && u.mode == e.mode) throw std::invalid_argument("uncertainty: " + label + " twice");
    }
    check_counts(label, e.n, e.failures);
    UncertainNode u;
    u.node = k;
    u.mode = e.mode;
    u.alpha = e.n - e.failures + 1.0;  // the uniform prior Beta(1, 1)
    u.beta = e.failures + 1.0;
    u.groups = following_groups(node, e.mode, 1.0 - static_cast<double>(e.failures) / e.n);
    out.push_back(std::move(u));
  }
  return out;
}

// The nodes whose explicit edges carry a module's point p for a mode without
// node evidence there: they follow that module's draws.
void add_module_followers(const Task& task, const std::vector<Uncertain>& modules, const Task& point,
                          std::vector<UncertainNode>& nodes) {
  const std::size_t with_evidence = nodes.size();
  for (std::size_t k = 0; k < task.nodes.size(); ++k) {
    const Node& node = task.nodes[k];
    for (std::size_t i = 0; node.subtask >= 0 && i < modules.size(); ++i) {
      const Uncertain& m = modules[i];
      if (m.subtask != node.subtask) continue;
      const bool own =
          std::any_of(nodes.begin(), nodes.begin() + static_cast<std::ptrdiff_t>(with_evidence),
                      [&](const UncertainNode& u) { return u.node == static_cast<int>(k) && u.mode == m.mode; });
      if (own) continue;
      UncertainNode u;
      u.node = static_cast<int>(k);
      u.mode = m.mode;
      u.module = static_cast<int>(i);
      u.groups = following_groups(node, m.mode, point.subtasks[node.subtask].module(m.mode)->p);
      if (!u.groups.empty()) nodes.push_back(std::move(u));
    }
  }
}

class Sampler {
 public:
  explicit Sampler(std::uint64_t seed) : rng_(seed) {}

  // Beta(a, b) as X / (X + Y) with X ~ Gamma(a), Y ~ Gamma(b).
  double beta(double a, double b) {
    const double x = std::gamma_distribution<double>(a, 1.0)(rng_);
    const double y = std::gamma_distribution<double>(b, 1.0)(rng_);
    return x / (x + y);
  }
  // Normal(mean, sd) conditioned on >= 0, by rejection: mean >= 0, so at
  // least half of the proposals are accepted.
  double nonnegative_normal(double mean, double sd) {
    if (sd == 0.0) return mean;
    for (;;) {
      const double v = mean + sd * normal_(rng_);
      if (v >= 0.0) return v;
    }
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// Quantile q of sorted values by linear interpolation between order
// statistics (Hyndman and Fan's type 7); +inf once either neighbour is.
double quantile(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(h));
  const std::size_t j = std::min(i + 1, sorted.size() - 1);
  if (!std::isfinite(sorted[j])) return sorted[j];
  return sorted[i] + (h - static_cast<double>(i)) * (sorted[j] - sorted[i]);
}

// Sets the explicit edge p of a node estimate's groups from its drawn p.
void draw_node(const UncertainNode& u, double p, Task& drawn) {
  for (const auto& [g, fractions] : u.groups) {
    Group& group = drawn.nodes[static_cast<std::size_t>(u.node)].groups[g];
    double sum = 0.0;
    for (const double f : fractions) sum += f * p;
    const double scale = sum > 1.0 ? 1.0 / sum : 1.0;  // the fractions sum to 1 up to rounding
    for (std::size_t i = 0; i < fractions.size(); ++i) group.edges[i].p[index_of(u.mode)] = fractions[i] * p * scale;
  }
}

}  // namespace

std::vector<CostInterval> predicted_cost_intervals(const Task& task, const std::vector<Plan>& plans,
                                                   const std::vector<ModuleEstimate>& evidence,
                                                   const UncertaintyOptions& options,
                                                   const std::vector<NodeEstimate>& node_evidence) {
  check_options(options);
  for (const Plan& plan : plans) check_plan(task, plan);
  Task drawn = task;
  const std::vector<Uncertain> uncertain = resolve(task, evidence, drawn);
  std::vector<UncertainNode> nodes = resolve_nodes(task, node_evidence);
  add_module_followers(task, uncertain, drawn, nodes);

  std::vector<CostInterval> out(plans.size());
  std::vector<std::vector<double>> costs(plans.size());
  std::vector<int> best(plans.size(), 0);
  {
    Evaluator point(drawn);
    for (std::size_t i = 0; i < plans.size(); ++i) out[i].point = point.evaluate(plans[i]);
  }
  Sampler sampler(options.seed);
  for (int draw = 0; draw < options.samples; ++draw) {
    for (const Uncertain& u : uncertain) {
      Module& m = *drawn.subtasks[u.subtask].modules[index_of(u.mode)];
      m.p = sampler.beta(u.alpha, u.beta);
      m.cost = sampler.nonnegative_normal(u.cost, u.cost_se);
    }
    // After the modules, so that empty node evidence leaves the draws as they were.
    for (const UncertainNode& u : nodes) {
      const double p = u.module < 0
                           ? sampler.beta(u.alpha, u.beta)
                           : drawn.subtasks[uncertain[static_cast<std::size_t>(u.module)].subtask].module(u.mode)->p;
      draw_node(u, p, drawn);
    }
    // The evaluator compiles module values at construction, so each draw
    // needs its own; it is shared by all plans of the draw.
    Evaluator evaluator(drawn);
    std::size_t cheapest = 0;
    for (std::size_t i = 0; i < plans.size(); ++i) {
      costs[i].push_back(evaluator.evaluate(plans[i]));
      if (costs[i].back() < costs[cheapest].back()) cheapest = i;
    }
    if (!plans.empty() && std::isfinite(costs[cheapest].back())) ++best[cheapest];
  }

  const auto fixed_cost = static_cast<int>(std::count_if(
      evidence.begin(), evidence.end(), [](const ModuleEstimate& e) { return e.n < 2 || !std::isfinite(e.cost_sd); }));
  const double tail = (1.0 - options.level) / 2.0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    std::vector<double>& c = costs[i];
    std::sort(c.begin(), c.end());
    CostInterval& r = out[i];
    r.samples = options.samples;
    r.infeasible = static_cast<int>(std::count_if(c.begin(), c.end(), [](double v) { return !std::isfinite(v); }));
    r.low = quantile(c, tail);
    r.high = quantile(c, 1.0 - tail);
    r.p_best = static_cast<double>(best[i]) / options.samples;
    r.fixed_cost = fixed_cost;
  }
  return out;
}

CostInterval predicted_cost_interval(const Task& task, const Plan& plan, const std::vector<ModuleEstimate>& evidence,
                                     const UncertaintyOptions& options,
                                     const std::vector<NodeEstimate>& node_evidence) {
  return predicted_cost_intervals(task, {plan}, evidence, options, node_evidence).front();
}

}  // namespace vap::planner
