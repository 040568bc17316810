#include "planner/evaluator.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vap::planner {

namespace {

// Probabilities that should be zero but carry rounding from a sum.
constexpr double kProbabilityNoise = 1e-12;
// Policy iteration switches action only on a strict improvement by this much
// (relative): that keeps every policy proper (no zero-cost loop is ever
// entered on a tie) and guarantees termination.
constexpr double kImprovement = 1e-12;
// Components at most this large are solved with a dense LU.
constexpr int kDenseLimit = 48;

Mode other(Mode mode) { return mode == Mode::Autonomous ? Mode::Manual : Mode::Autonomous; }

}  // namespace

// Linear-algebra buffers of solve_loop, reused across solves.
struct Evaluator::LinearScratch {
  Eigen::VectorXd x, b;
  Eigen::MatrixXd dense;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::SparseMatrix<double> sparse;
  std::vector<Eigen::Triplet<double>> triplets;
};

Evaluator::~Evaluator() = default;
Evaluator::Evaluator(Evaluator&&) noexcept = default;
Evaluator& Evaluator::operator=(Evaluator&&) noexcept = default;

Evaluator::Evaluator(const Task& task) : linear_(std::make_unique<LinearScratch>()) {
  compile(task);
  find_components();
  plan_ = all_manual_plan(task);
  value_.assign(nodes_.size(), kInfeasible);
  group_.assign(nodes_.size(), -1);
  saved_.assign(nodes_.size(), 0);
  local_of_.assign(nodes_.size(), -1);
  dirty_.assign((components_.size() + 63) / 64, 0);
}

void Evaluator::compile(const Task& task) {
  start_ = task.start;
  goal_ = task.goal;
  subtask_nodes_.assign(task.subtasks.size(), {});
  for (const Subtask& s : task.subtasks) {
    switchable_.push_back(s.switchable());
    has_mode_.push_back({s.modules[0].has_value(), s.modules[1].has_value()});
  }
  for (int n = 0; n < static_cast<int>(task.nodes.size()); ++n) {
    const Node& node = task.nodes[n];
    CompiledNode cn{node.subtask, static_cast<int>(groups_.size()), static_cast<int>(node.groups.size())};
    if (node.subtask >= 0) subtask_nodes_[node.subtask].push_back(n);
    for (const Group& g : node.groups) {
      CompiledGroup cg{};
      // A mode the subtask lacks never runs: no failure edge (not node 0).
      cg.fail_goto[0] = cg.fail_goto[1] = kNoNode;
      cg.first_edge = static_cast<int>(edges_.size());
      cg.edge_count = static_cast<int>(g.edges.size());
      cg.first_condition = static_cast<int>(conditions_.size());
      cg.condition_count = static_cast<int>(g.when.size());
      for (const Condition& c : g.when) {
        conditions_.push_back(c);
        // A condition on a subtask makes this node depend on its mode.
        auto& list = subtask_nodes_[c.subtask];
        if (std::find(list.begin(), list.end(), n) == list.end()) list.push_back(n);
      }
      for (const Edge& e : g.edges) edges_.push_back({e.to, {0.0, 0.0}});
      for (int m = 0; m < 2; ++m) {
        double p = 1.0, c = 0.0;  // a node without a subtask: free and certain
        if (node.subtask >= 0) {
          const auto& module = task.subtasks[node.subtask].modules[m];
          if (!module) continue;  // this mode never runs here
          p = module->p;
          c = module->cost;
        }
        double fail = 0.0;
        if (g.explicit_p) {
          double sum = 0.0;
          for (int i = 0; i < cg.edge_count; ++i) {
            edges_[cg.first_edge + i].q[m] = g.edges[i].p[m];
            sum += g.edges[i].p[m];
          }
          fail = 1.0 - sum;
        } else {
          // Shares sum to one (validated), so the group fails exactly when
          // the module does.
          for (int i = 0; i < cg.edge_count; ++i) edges_[cg.first_edge + i].q[m] = p * g.edges[i].share;
          fail = 1.0 - p;
        }
        if (fail < kProbabilityNoise) fail = 0.0;
        cg.fail_p[m] = fail;
        cg.fail_goto[m] = g.on_failure[m].goto_node;
        cg.base[m] = c + (fail > 0.0 ? fail * g.on_failure[m].cost : 0.0);
      }
      groups_.push_back(cg);
    }
    nodes_.push_back(cn);
  }
}

// Tarjan's algorithm, iterative. It emits each component after every
// component it can reach, which is the order children-first we solve in.
void Evaluator::find_components() {
  const int n = static_cast<int>(nodes_.size());
  std::vector<std::vector<int>> out(n);
  for (int v = 0; v < n; ++v) {
    const CompiledNode& node = nodes_[v];
    for (int g = node.first_group; g < node.first_group + node.group_count; ++g) {
      const CompiledGroup& cg = groups_[g];
      for (int e = cg.first_edge; e < cg.first_edge + cg.edge_count; ++e) out[v].push_back(edges_[e].to);
      for (int m = 0; m < 2; ++m) {
        if (cg.fail_goto[m] != kNoNode) out[v].push_back(cg.fail_goto[m]);
      }
    }
    std::sort(out[v].begin(), out[v].end());
    out[v].erase(std::unique(out[v].begin(), out[v].end()), out[v].end());
  }

  std::vector<int> index(n, -1), low(n, 0), stack;
  std::vector<std::uint8_t> on_stack(n, 0);
  component_of_.assign(n, -1);
  int counter = 0;
  struct Frame {
    int v;
    std::size_t next;
  };
  std::vector<Frame> call;
  for (int root = 0; root < n; ++root) {
    if (index[root] >= 0) continue;
    call.push_back({root, 0});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!call.empty()) {
      Frame& f = call.back();
      if (f.next < out[f.v].size()) {
        const int w = out[f.v][f.next++];
        if (index[w] < 0) {
          index[w] = low[w] = counter++;
          stack.push_back(w);
          on_stack[w] = 1;
          call.push_back({w, 0});
        } else if (on_stack[w]) {
          low[f.v] = std::min(low[f.v], index[w]);
        }
        continue;
      }
      const int v = f.v;
      call.pop_back();
      if (!call.empty()) low[call.back().v] = std::min(low[call.back().v], low[v]);
      if (low[v] != index[v]) continue;
      Component c{static_cast<int>(members_.size()), 0, false, 0, 0};
      const int id = static_cast<int>(components_.size());
      int w;
      do {
        w = stack.back();
        stack.pop_back();
        on_stack[w] = 0;
        component_of_[w] = id;
        members_.push_back(w);
        ++c.member_count;
      } while (w != v);
      // Members in file order, so the solve is independent of DFS order.
      std::sort(members_.begin() + c.first_member, members_.end());
      c.loop = c.member_count > 1;  // a lone node's retry is solved in closed form
      has_loops_ = has_loops_ || c.loop;
      components_.push_back(c);
    }
  }

  std::vector<std::vector<int>> parents(components_.size());
  for (int v = 0; v < n; ++v) {
    for (int w : out[v]) {
      if (component_of_[w] != component_of_[v]) parents[component_of_[w]].push_back(component_of_[v]);
    }
  }
  for (std::size_t c = 0; c < components_.size(); ++c) {
    auto& list = parents[c];
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    components_[c].first_parent = static_cast<int>(parents_.size());
    components_[c].parent_count = static_cast<int>(list.size());
    parents_.insert(parents_.end(), list.begin(), list.end());
  }
}

int Evaluator::mode_index(int node) const {
  const int s = nodes_[node].subtask;
  return s < 0 ? 0 : index_of(plan_[s]);
}

bool Evaluator::enabled(const CompiledGroup& g) const {
  for (int i = g.first_condition; i < g.first_condition + g.condition_count; ++i) {
    if (plan_[conditions_[i].subtask] != conditions_[i].mode) return false;
  }
  return true;
}

double Evaluator::group_value(const CompiledGroup& g, int m, int node) const {
  double v = g.base[m];
  // Zero-probability targets are skipped so an unreachable dead end never
  // turns 0 * inf into NaN.
  for (int e = g.first_edge; e < g.first_edge + g.edge_count; ++e) {
    const double q = edges_[e].q[m];
    if (q > 0.0) v += q * value_[edges_[e].to];
  }
  const double f = g.fail_p[m];
  if (f > 0.0 && g.fail_goto[m] != kNoNode) {
    // A retry (goto the node itself) has the closed form v / (1 - f): the
    // node's one-member failure loop, solved without the loop solver.
    if (g.fail_goto[m] == node) return f < 1.0 ? v / (1.0 - f) : kInfeasible;
    v += f * value_[g.fail_goto[m]];
  }
  return v;
}

void Evaluator::set_value(int node, double value, int group) {
  if (logging_ && !saved_[node]) {
    saved_[node] = 1;
    undo_.push_back({node, value_[node], group_[node]});
  }
  value_[node] = value;
  group_[node] = group;
}

bool Evaluator::solve_node(int n) {
  double best = kInfeasible;
  int best_group = -1;
  if (n == goal_) {
    best = 0.0;
  } else {
    const CompiledNode& node = nodes_[n];
    const int m = mode_index(n);
    for (int g = 0; g < node.group_count; ++g) {
      const CompiledGroup& cg = groups_[node.first_group + g];
      if (!enabled(cg)) continue;
      const double v = group_value(cg, m, n);
      if (v < best) {
        best = v;
        best_group = g;
      }
    }
  }
  if (best == value_[n] && best_group == group_[n]) return false;
  set_value(n, best, best_group);
  return true;
}

bool Evaluator::solve_component(int component) {
  const Component& c = components_[component];
  if (!c.loop) return solve_node(members_[c.first_member]);
  return solve_loop(c);
}

// A failure loop: min over policies of expected cost to leave the component,
// a stochastic shortest-path problem. First the members that can leave with
// probability one (the rest are infeasible: docs/task-files.md §3), then policy
// iteration from the proper policy that construction yields.
bool Evaluator::solve_loop(const Component& c) {
  const int k = c.member_count;
  const int* member = members_.data() + c.first_member;
  for (int i = 0; i < k; ++i) local_of_[member[i]] = i;

  actions_.clear();
  internal_.clear();
  first_action_.assign(k + 1, 0);
  for (int i = 0; i < k; ++i) {
    first_action_[i] = static_cast<int>(actions_.size());
    const int n = member[i];
    if (n == goal_) continue;  // the goal has no next, so it is never in a loop
    const CompiledNode& node = nodes_[n];
    const int m = mode_index(n);
    for (int g = 0; g < node.group_count; ++g) {
      const CompiledGroup& cg = groups_[node.first_group + g];
      if (!enabled(cg)) continue;
      Action a{i, g, cg.base[m], false, true, static_cast<int>(internal_.size()), 0};
      auto target = [&](int to, double p) {
        if (p <= 0.0) return;
        if (local_of_[to] >= 0) {
          internal_.push_back({local_of_[to], p});
          ++a.internal_count;
        } else {
          a.exits = true;
          a.constant += p * value_[to];
        }
      };
      for (int e = cg.first_edge; e < cg.first_edge + cg.edge_count; ++e) target(edges_[e].to, edges_[e].q[m]);
      if (cg.fail_p[m] > 0.0) {
        if (cg.fail_goto[m] == kNoNode) {
          a.exits = true;  // the failure ends the trial
        } else {
          target(cg.fail_goto[m], cg.fail_p[m]);
        }
      }
      a.usable = a.constant < kInfeasible;
      actions_.push_back(a);
    }
  }
  first_action_[k] = static_cast<int>(actions_.size());

  std::vector<std::uint8_t>& in = in_;
  std::vector<std::uint8_t>& reach = reach_;
  std::vector<int>& policy = policy_;
  in.assign(k, 1);
  reach.assign(k, 0);
  policy.assign(k, -1);
  // Which members end the trial for sure under `candidate` (one action per
  // member, -1 for none); returns whether all of them do.
  auto proper = [&](const std::vector<int>& candidate) {
    std::fill(reach.begin(), reach.end(), 0);
    int reached = 0;
    for (bool grew = true; grew;) {
      grew = false;
      for (int i = 0; i < k; ++i) {
        if (reach[i] || candidate[i] < 0) continue;
        const Action& a = actions_[candidate[i]];
        bool progress = a.exits;
        for (int j = a.first_internal; !progress && j < a.first_internal + a.internal_count; ++j) {
          progress = reach[internal_[j].member];
        }
        if (progress) {
          reach[i] = 1;
          ++reached;
          grew = true;
        }
      }
    }
    return reached == k;
  };

  // Warm start: the policy the component had before, if its groups are still
  // enabled and usable and it still ends the trial from every member, makes
  // the reachability search unnecessary and policy iteration converge at once
  // (the Gray-code search and VAP+ change one subtask at a time).
  bool warm = true;
  for (int i = 0; i < k && warm; ++i) {
    for (int ai = first_action_[i]; ai < first_action_[i + 1]; ++ai) {
      if (actions_[ai].group == group_[member[i]] && actions_[ai].usable) policy[i] = ai;
    }
    warm = policy[i] >= 0;
  }
  warm = warm && proper(policy);

  auto safe = [&](const Action& a) {
    if (!a.usable) return false;
    for (int j = a.first_internal; j < a.first_internal + a.internal_count; ++j) {
      if (!in[internal_[j].member]) return false;
    }
    return true;
  };
  // Otherwise almost-sure reachability of the exits: shrink `in` until every
  // member in it can reach an exit while never leaving it; the action that
  // first made each member reach is a proper policy to start from.
  while (!warm) {
    std::fill(reach.begin(), reach.end(), 0);
    bool grew = true;
    while (grew) {
      grew = false;
      for (int i = 0; i < k; ++i) {
        if (!in[i] || reach[i]) continue;
        for (int ai = first_action_[i]; ai < first_action_[i + 1]; ++ai) {
          const Action& a = actions_[ai];
          if (!safe(a)) continue;
          bool progress = a.exits;
          for (int j = a.first_internal; !progress && j < a.first_internal + a.internal_count; ++j) {
            progress = reach[internal_[j].member];
          }
          if (progress) {
            reach[i] = 1;
            policy[i] = ai;
            grew = true;
            break;
          }
        }
      }
    }
    bool same = true;
    for (int i = 0; i < k; ++i) {
      if (in[i] && !reach[i]) {
        in[i] = 0;
        same = false;
      }
    }
    if (same) break;
  }

  std::vector<int>& solved = solved_;  // row -> local index
  std::vector<int>& row_of = row_of_;
  solved.clear();
  row_of.assign(k, -1);
  for (int i = 0; i < k; ++i) {
    if (in[i]) {
      row_of[i] = static_cast<int>(solved.size());
      solved.push_back(i);
    }
  }
  const int rows = static_cast<int>(solved.size());
  Eigen::VectorXd& x = linear_->x;
  x.setZero(rows);

  auto action_value = [&](const Action& a) {
    double v = a.constant;
    for (int j = a.first_internal; j < a.first_internal + a.internal_count; ++j) {
      v += internal_[j].p * x[row_of[internal_[j].member]];
    }
    return v;
  };

  if (rows > 0) {
    Eigen::VectorXd& b = linear_->b;
    Eigen::MatrixXd& dense = linear_->dense;
    Eigen::SparseMatrix<double>& sparse = linear_->sparse;
    std::vector<Eigen::Triplet<double>>& triplets = linear_->triplets;
    b.resize(rows);
    // Policies strictly improve, so there are finitely many iterations; the
    // bound only guards against a numerical pathology.
    for (int iteration = 0; iteration < 10000; ++iteration) {
      if (rows <= kDenseLimit) {
        dense.setIdentity(rows, rows);
        for (int r = 0; r < rows; ++r) {
          const Action& a = actions_[policy[solved[r]]];
          b[r] = a.constant;
          for (int j = a.first_internal; j < a.first_internal + a.internal_count; ++j) {
            dense(r, row_of[internal_[j].member]) -= internal_[j].p;
          }
        }
        linear_->lu.compute(dense);
        x = linear_->lu.solve(b);
      } else {
        triplets.clear();
        for (int r = 0; r < rows; ++r) {
          const Action& a = actions_[policy[solved[r]]];
          b[r] = a.constant;
          triplets.emplace_back(r, r, 1.0);
          for (int j = a.first_internal; j < a.first_internal + a.internal_count; ++j) {
            triplets.emplace_back(r, row_of[internal_[j].member], -internal_[j].p);
          }
        }
        sparse.resize(rows, rows);
        sparse.setFromTriplets(triplets.begin(), triplets.end());
        Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
        lu.compute(sparse);
        if (lu.info() != Eigen::Success) throw std::runtime_error("sparse LU failed on a proper policy");
        x = lu.solve(b);
      }
      bool improved = false;
      for (int r = 0; r < rows; ++r) {
        const int i = solved[r];
        double best = x[r];
        for (int ai = first_action_[i]; ai < first_action_[i + 1]; ++ai) {
          if (ai == policy[i] || !safe(actions_[ai])) continue;
          const double v = action_value(actions_[ai]);
          if (v < best - kImprovement * std::max(1.0, std::fabs(best))) {
            best = v;
            policy[i] = ai;
            improved = true;
          }
        }
      }
      if (!improved) break;
    }

    // Ties go to the first group, as in solve_node: switch each member to
    // its first action within the tolerance of the best, then keep the
    // switch only where the trial still ends (a tie may be a free loop that
    // never ends). Members that still reach an exit under the switched
    // policy reach it through members that keep their switch, so the
    // policy stays proper.
    std::vector<int> tied;  // allocated only when there is a tie
    for (int r = 0; r < rows; ++r) {
      const int i = solved[r];
      for (int ai = first_action_[i]; ai < policy[i]; ++ai) {
        if (!safe(actions_[ai])) continue;
        if (action_value(actions_[ai]) <= x[r] + kImprovement * std::max(1.0, std::fabs(x[r]))) {
          if (tied.empty()) tied = policy;
          tied[i] = ai;
          break;
        }
      }
    }
    if (!tied.empty()) {
      for (int i = 0; i < k; ++i) {
        if (!in[i]) tied[i] = -1;
      }
      proper(tied);
      for (int i : solved) {
        if (reach[i]) policy[i] = tied[i];
      }
    }
  }

  bool changed = false;
  for (int i = 0; i < k; ++i) {
    const int n = member[i];
    double v = kInfeasible;
    int g = -1;
    if (in[i]) {
      v = std::max(0.0, x[row_of[i]]);  // costs are >= 0; drop rounding below
      g = actions_[policy[i]].group;
    }
    if (v != value_[n] || g != group_[n]) {
      set_value(n, v, g);
      changed = true;
    }
    local_of_[n] = -1;
  }
  return changed;
}

double Evaluator::evaluate(const Plan& plan) {
  if (plan.size() != subtask_nodes_.size()) throw std::invalid_argument("plan size does not match the task");
  for (std::size_t s = 0; s < plan.size(); ++s) {
    if (!has_mode_[s][index_of(plan[s])]) throw std::invalid_argument("plan runs a module the subtask does not have");
  }
  plan_ = plan;
  bounds_ready_ = false;
  for (std::size_t c = 0; c < components_.size(); ++c) solve_component(static_cast<int>(c));
  return value_[start_];
}

double Evaluator::propagate(int subtask, bool keep) {
  if (subtask < 0 || subtask >= static_cast<int>(switchable_.size()) || !switchable_[subtask]) {
    throw std::invalid_argument("only a switchable subtask can change mode");
  }
  plan_[subtask] = other(plan_[subtask]);
  logging_ = !keep;
  std::size_t lowest = dirty_.size();
  for (int n : subtask_nodes_[subtask]) {
    const std::size_t c = static_cast<std::size_t>(component_of_[n]);
    dirty_[c / 64] |= std::uint64_t{1} << (c % 64);
    lowest = std::min(lowest, c / 64);
  }
  for (std::size_t w = lowest; w < dirty_.size(); ++w) {
    while (dirty_[w]) {
      const int bit = __builtin_ctzll(dirty_[w]);
      dirty_[w] &= dirty_[w] - 1;
      const int c = static_cast<int>(w * 64) + bit;
      if (!solve_component(c)) continue;
      const Component& comp = components_[c];
      // Parents come later in the order, so the scan still reaches them.
      for (int i = comp.first_parent; i < comp.first_parent + comp.parent_count; ++i) {
        const std::size_t p = static_cast<std::size_t>(parents_[i]);
        dirty_[p / 64] |= std::uint64_t{1} << (p % 64);
      }
    }
  }
  const double result = value_[start_];
  if (keep) bounds_ready_ = false;
  if (!keep) {
    for (auto it = undo_.rbegin(); it != undo_.rend(); ++it) {
      value_[it->node] = it->value;
      group_[it->node] = it->group;
      saved_[it->node] = 0;
    }
    undo_.clear();
    logging_ = false;
    plan_[subtask] = other(plan_[subtask]);
  }
  return result;
}

void Evaluator::prepare_bounds() {
  reach_bound_.assign(nodes_.size(), 0.0);
  reach_bound_[start_] = 1.0;
  std::vector<double> most(nodes_.size(), 0.0);  // per target, for one node
  std::vector<int> targets;
  for (int c = static_cast<int>(components_.size()) - 1; c >= 0; --c) {  // parents first
    const int n = members_[components_[c].first_member];
    const double r = std::min(1.0, reach_bound_[n]);  // each node is visited at most once
    if (r == 0.0 || n == goal_) continue;
    const CompiledNode& node = nodes_[n];
    // Any group, in either mode, may be the one a plan and its policy use
    // (the flip being bounded changes modes and `when`): per target, the
    // largest probability of moving there (a retry's closed form: q / (1 - f)).
    // A mode the subtask lacks compiles to zero probabilities.
    for (int g = node.first_group; g < node.first_group + node.group_count; ++g) {
      for (int m = 0; m < 2; ++m) {
        // Edges of one group to the same target add up.
        group_transfers(groups_[g], m, n, transfers_);
        std::sort(transfers_.begin(), transfers_.end());
        for (std::size_t i = 0; i < transfers_.size();) {
          const int to = transfers_[i].first;
          double p = 0.0;
          for (; i < transfers_.size() && transfers_[i].first == to; ++i) p += transfers_[i].second;
          if (most[to] == 0.0) targets.push_back(to);
          most[to] = std::max(most[to], p);
        }
      }
    }
    for (int t : targets) {
      reach_bound_[t] += r * most[t];
      most[t] = 0.0;
    }
    targets.clear();
  }
  bounds_ready_ = true;
}

// Where a group of `node` moves in mode `m`, with the weight of each target's
// value in the group's value: its transition probability, scaled by
// 1 / (1 - f) for a retry (the closed form of group_value).
void Evaluator::group_transfers(const CompiledGroup& g, int m, int node,
                                std::vector<std::pair<int, double>>& out) const {
  out.clear();
  const double f = g.fail_p[m];
  const bool retry = f > 0.0 && g.fail_goto[m] == node;
  if (retry && f >= 1.0) return;  // never leaves
  const double scale = retry ? 1.0 / (1.0 - f) : 1.0;
  for (int e = g.first_edge; e < g.first_edge + g.edge_count; ++e) {
    if (edges_[e].q[m] > 0.0) out.emplace_back(edges_[e].to, edges_[e].q[m] * scale);
  }
  if (f > 0.0 && !retry && g.fail_goto[m] != kNoNode) out.emplace_back(g.fail_goto[m], f);
}

double Evaluator::flip_lower_bound(int subtask) {
  if (subtask < 0 || subtask >= static_cast<int>(switchable_.size()) || !switchable_[subtask]) {
    throw std::invalid_argument("only a switchable subtask can change mode");
  }
  const double now = value_[start_];
  if (has_loops_ || !(now < kInfeasible)) return -kInfeasible;
  if (!bounds_ready_) prepare_bounds();
  plan_[subtask] = other(plan_[subtask]);
  double fall = 0.0;
  for (int n : subtask_nodes_[subtask]) {
    if (reach_bound_[n] == 0.0) continue;
    const CompiledNode& node = nodes_[n];
    const int m = mode_index(n);
    double best = kInfeasible;
    for (int g = node.first_group; g < node.first_group + node.group_count; ++g) {
      if (enabled(groups_[g])) best = std::min(best, group_value(groups_[g], m, n));
    }
    if (best < value_[n]) fall += std::min(1.0, reach_bound_[n]) * (value_[n] - best);
  }
  plan_[subtask] = other(plan_[subtask]);
  return std::isfinite(fall) ? now - fall : -kInfeasible;
}

double Evaluator::try_flip(int subtask) { return propagate(subtask, false); }
double Evaluator::flip(int subtask) { return propagate(subtask, true); }

Evaluation evaluate_plan(const Task& task, const Plan& plan) {
  Evaluator evaluator(task);
  Evaluation out;
  out.expected_cost = evaluator.evaluate(plan);
  out.node_costs = evaluator.node_costs();
  out.node_groups = evaluator.node_groups();
  return out;
}

}  // namespace vap::planner
