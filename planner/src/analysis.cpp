#include "planner/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vap::planner {

bool same_cost(double a, double b) {
  if (a == b) return true;  // also both infeasible
  if (!std::isfinite(a) || !std::isfinite(b)) return false;  // finite never ties infeasible
  return std::fabs(a - b) <= kTieTolerance * std::max(std::fabs(a), std::fabs(b));
}

namespace {

// Strictly cheaper beyond the tie tolerance; a finite cost beats infeasible.
bool cheaper(double a, double b) { return a < b && !same_cost(a, b); }

}  // namespace

std::vector<int> vap_ranking(const Task& task) {
  std::vector<int> ranking = task.switchable();
  std::stable_sort(ranking.begin(), ranking.end(), [&](int a, int b) {
    const Module& ma = *task.subtasks[a].module(Mode::Autonomous);
    const Module& mb = *task.subtasks[b].module(Mode::Autonomous);
    if (ma.p != mb.p) return ma.p > mb.p;
    return ma.cost < mb.cost;  // stable_sort keeps file order for the rest
  });
  return ranking;
}

std::vector<LevelPlan> vap_levels(const Task& task, const std::vector<int>& ranking, Evaluator& evaluator) {
  std::vector<LevelPlan> levels;
  LevelPlan level;
  level.expected_cost = evaluator.evaluate(all_manual_plan(task));
  levels.push_back(level);
  for (int s : ranking) {
    ++level.level;
    level.expected_cost = evaluator.flip(s);
    level.autonomous.push_back(s);
    levels.push_back(level);
  }
  for (LevelPlan& l : levels) std::sort(l.autonomous.begin(), l.autonomous.end());
  return levels;
}

VapPlus vap_plus(const Task& task, Evaluator& evaluator) {
  VapPlus out;
  const std::vector<int> switchable = task.switchable();
  VapPlusLevel level;
  level.expected_cost = evaluator.evaluate(all_manual_plan(task));
  out.levels.push_back(level);
  std::vector<std::uint8_t> autonomous(task.subtasks.size(), 0);
  struct Candidate {
    double bound;
    int subtask;
  };
  struct Tried {
    double cost;
    int subtask;
  };
  std::vector<Candidate> candidates;
  std::vector<Tried> tried;
  for (std::size_t j = 0; j < switchable.size(); ++j) {
    // Exact greedy step, pruned: candidates in order of a lower bound on
    // their cost; once the bound exceeds the best exact cost found, no later
    // candidate can win (thesis lemma 1 makes each step local; the bound
    // makes most candidates need no re-evaluation at all).
    candidates.clear();
    for (int s : switchable) {
      if (!autonomous[s]) candidates.push_back({evaluator.flip_lower_bound(s), s});
    }
    std::stable_sort(candidates.begin(), candidates.end(),
                     [](const Candidate& a, const Candidate& b) { return a.bound < b.bound; });
    double least = kInfeasible;
    tried.clear();
    for (const Candidate& c : candidates) {
      if (!tried.empty() && cheaper(least, c.bound)) break;
      const double cost = evaluator.try_flip(c.subtask);
      tried.push_back({cost, c.subtask});
      least = std::min(least, cost);
    }
    // The first in file order of those that tie with the least cost; a
    // finite cost never ties an infeasible one.
    int best = -1;
    for (const Tried& t : tried) {
      if (same_cost(t.cost, least) && (best < 0 || t.subtask < best)) best = t.subtask;
    }
    autonomous[best] = 1;
    level.level = static_cast<int>(j + 1);
    level.expected_cost = evaluator.flip(best);
    level.flipped = best;
    level.autonomous.push_back(best);
    std::sort(level.autonomous.begin(), level.autonomous.end());
    out.levels.push_back(level);
  }

  double best_cost = kInfeasible;
  double largest = 0.0;
  for (const VapPlusLevel& l : out.levels) {
    if (!(l.expected_cost < kInfeasible)) continue;
    largest = std::max(largest, l.expected_cost);
    if (out.optimal_level < 0 || l.expected_cost < best_cost || same_cost(l.expected_cost, best_cost)) {
      out.optimal_level = l.level;  // ties: the higher level
      best_cost = std::min(best_cost, l.expected_cost);
    }
  }

  // Convex in the extended sense: the feasible levels are one run, and the
  // second differences inside it are not negative.
  const int n = static_cast<int>(out.levels.size());
  int first = -1, last = -1;
  for (int j = 0; j < n; ++j) {
    if (out.levels[j].expected_cost < kInfeasible) {
      if (first < 0) first = j;
      last = j;
    }
  }
  for (int j = first + 1; first >= 0 && j < last; ++j) {
    const double c = out.levels[j].expected_cost;
    if (!(c < kInfeasible)) {
      out.convex = false;
      out.convexity_fails_at = j;
      break;
    }
    const double second = out.levels[j - 1].expected_cost - 2.0 * c + out.levels[j + 1].expected_cost;
    if (second < -1e-9 * largest) {
      out.convex = false;
      out.convexity_fails_at = j;
      break;
    }
  }
  return out;
}

ExactOptimum exact_optimum(const Task& task, Evaluator& evaluator) {
  const std::vector<int> switchable = task.switchable();
  const int k = static_cast<int>(switchable.size());
  if (k > 62) throw std::invalid_argument("exact search over more than 62 switchable subtasks");
  ExactOptimum out;
  // Gray code: each plan differs from the previous one in one subtask, so
  // every step is one incremental re-evaluation.
  std::uint64_t mask = 0, best_mask = 0;
  double best = evaluator.evaluate(all_manual_plan(task));
  out.plans_evaluated = 1;
  const std::uint64_t count = std::uint64_t{1} << k;
  for (std::uint64_t i = 1; i < count; ++i) {
    const int bit = __builtin_ctzll(i);
    mask ^= std::uint64_t{1} << bit;
    const double cost = evaluator.flip(switchable[bit]);
    ++out.plans_evaluated;
    bool take = cheaper(cost, best);
    if (!take && same_cost(cost, best) && cost < kInfeasible) {
      const int a = __builtin_popcountll(mask), b = __builtin_popcountll(best_mask);
      const std::uint64_t differ = mask ^ best_mask;
      take = a > b || (a == b && (mask & (differ & (~differ + 1))) != 0);
    }
    if (take) {
      best = cost;
      best_mask = mask;
    }
  }
  out.expected_cost = best;
  for (int b = 0; b < k; ++b) {
    if (best_mask & (std::uint64_t{1} << b)) out.autonomous.push_back(switchable[b]);
  }
  return out;
}

Analysis analyze(const Task& task, const AnalysisOptions& options) {
  Analysis a;
  Evaluator evaluator(task);
  a.switchable = task.switchable();
  a.all_manual = evaluator.evaluate(all_manual_plan(task));
  a.all_autonomous = evaluator.evaluate(plan_with_autonomous(task, a.switchable));
  a.vap_ranking = vap_ranking(task);
  a.vap_levels = vap_levels(task, a.vap_ranking, evaluator);
  a.vap_plus = vap_plus(task, evaluator);
  if (options.exact && static_cast<int>(a.switchable.size()) <= options.exact_limit) {
    a.exact = exact_optimum(task, evaluator);
    const double exact = a.exact->expected_cost;
    if (a.vap_plus.optimal_level >= 0 && exact < kInfeasible) {
      const double greedy = a.vap_plus.levels[a.vap_plus.optimal_level].expected_cost;
      if (exact > 0.0) {
        a.greedy_gap = (greedy - exact) / exact;
      } else if (greedy == 0.0) {
        a.greedy_gap = 0.0;
      }
    }
  }
  return a;
}

}  // namespace vap::planner
