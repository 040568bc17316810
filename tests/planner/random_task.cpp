#include "random_task.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <sstream>
#include <vector>

namespace vap::planner::testing {

namespace {

// Own distributions on top of mt19937_64 (whose output the standard fixes),
// so a seed gives the same task with every standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int below(int n) { return static_cast<int>(engine_() % static_cast<std::uint64_t>(n)); }
  int between(int lo, int hi) { return lo + below(hi - lo + 1); }  // inclusive
  bool chance(double p) { return uniform() < p; }
  template <typename T>
  void shuffle(std::vector<T>& v) {  // Fisher-Yates
    for (int i = static_cast<int>(v.size()) - 1; i > 0; --i) std::swap(v[i], v[below(i + 1)]);
  }

 private:
  std::mt19937_64 engine_;
};

// Probabilities of success with the edge cases 0 and 1 now and then.
double random_p(Rng& rng) {
  const double r = rng.uniform();
  if (r < 0.06) return 0.0;
  if (r < 0.16) return 1.0;
  return rng.uniform(0.2, 1.0);
}

double random_cost(Rng& rng, double zero_chance) { return rng.chance(zero_chance) ? 0.0 : rng.uniform(0.0, 10.0); }

class Generator {
 public:
  Generator(std::uint64_t seed, const RandomTaskOptions& options) : seed_(seed), rng_(seed), o_(options) {}

  Task run() {
    task_.name = "random-" + std::to_string(seed_);
    task_.cost_unit = "s";
    make_subtasks();
    make_nodes();
    return std::move(task_);
  }

 private:
  void make_subtasks() {
    const int k = std::max(0, o_.subtasks), f = std::max(0, o_.fixed_subtasks);
    std::vector<std::uint8_t> fixed(k + f, 0);
    std::fill(fixed.begin() + k, fixed.end(), 1);
    rng_.shuffle(fixed);
    for (int i = 0; i < k + f; ++i) {
      Subtask s;
      s.id = "s" + std::to_string(i);
      s.name = "Subtask " + std::to_string(i);
      for (int m = 0; m < 2; ++m) s.modules[m] = Module{random_p(rng_), random_cost(rng_, 0.1)};
      if (fixed[i]) s.modules[rng_.below(2)].reset();
      if (!fixed[i]) switchable_.push_back(i);
      task_.subtasks.push_back(std::move(s));
    }
  }

  // Nodes in order S, n1 .. nN, G; success edges only point forward.
  void make_nodes() {
    const int subtasks = static_cast<int>(task_.subtasks.size());
    const int inner = std::max(1, subtasks * std::max(1, o_.nodes_per_subtask));
    const int count = inner + 2;
    task_.nodes.resize(count);
    task_.start = 0;
    task_.goal = count - 1;
    task_.nodes[0].id = "S";
    task_.nodes[task_.goal].id = "G";
    std::vector<int> order(subtasks);
    std::iota(order.begin(), order.end(), 0);
    rng_.shuffle(order);
    for (int i = 1; i <= inner; ++i) {
      Node& node = task_.nodes[i];
      node.id = "n" + std::to_string(i);
      // Every subtask runs at about nodes_per_subtask nodes; some nodes only pass through.
      if (subtasks > 0 && !rng_.chance(0.1)) node.subtask = order[(i - 1) % subtasks];
    }
    for (int i = 0; i < task_.goal; ++i) make_groups(i);
  }

  int forward_target(int from) {
    if (rng_.chance(0.04)) return task_.goal;
    return std::min(task_.goal, from + 1 + rng_.below(4));
  }

  int goto_target(int from) {
    if (!o_.backward_gotos) return std::min(task_.goal, from + 1 + rng_.below(6));
    const double r = rng_.uniform();
    if (r < 0.25) return from;                                    // retry
    if (r < 0.45) return task_.start;                             // reset
    if (r < 0.85) return std::max(0, from - rng_.between(1, 4));  // fall back a little
    return std::min(task_.goal, from + 1 + rng_.below(6));        // skip ahead
  }

  // A failure transition per mode; equal for both modes unless the node runs
  // a switchable subtask and `per_mode`.
  std::array<FailureTransition, 2> failure(int node, bool per_mode) {
    auto one = [&] {
      FailureTransition t{random_cost(rng_, 0.3), kNoNode};
      if (rng_.chance(o_.goto_probability)) t.goto_node = goto_target(node);
      return t;
    };
    const FailureTransition first = one();
    const bool differ =
        per_mode && task_.nodes[node].subtask >= 0 && task_.subtasks[task_.nodes[node].subtask].switchable();
    return {first, differ ? one() : first};
  }

  std::vector<Condition> condition() {
    std::vector<Condition> when;
    const int entries = std::min<int>(static_cast<int>(switchable_.size()), rng_.between(1, 2));
    for (int e = 0; e < entries; ++e) {
      const int s = switchable_[rng_.below(static_cast<int>(switchable_.size()))];
      if (e > 0 && when[0].subtask == s) break;
      when.push_back({s, rng_.chance(0.5) ? Mode::Autonomous : Mode::Manual});
    }
    return when;
  }

  Group group(int node, int edges) {
    Group g;
    const Node& owner = task_.nodes[node];
    const bool fixed = owner.subtask >= 0 && !task_.subtasks[owner.subtask].switchable();
    const bool modeless = owner.subtask < 0 || fixed;
    g.explicit_p = o_.explicit_p && rng_.chance(0.2);
    // Shares and explicit p in sixteenths, so sums come out exactly.
    std::vector<int> share_16(edges, 0);
    if (!g.explicit_p && edges > 1 && rng_.chance(0.5)) {
      int left = 16;
      for (int e = 0; e + 1 < edges; ++e) {
        share_16[e] = rng_.between(1, left - (edges - 1 - e));
        left -= share_16[e];
      }
      share_16[edges - 1] = left;
    }
    std::array<std::vector<int>, 2> p_16;
    for (int m = 0; m < 2 && g.explicit_p; ++m) {
      if (m == 1 && modeless) {
        p_16[1] = p_16[0];
        break;
      }
      int left = rng_.chance(0.4) ? 16 : rng_.between(0, 16);
      for (int e = 0; e < edges; ++e) {
        const int q = e + 1 == edges && rng_.chance(0.5) ? left : rng_.between(0, left);
        p_16[m].push_back(q);
        left -= q;
      }
    }
    for (int e = 0; e < edges; ++e) {
      Edge edge;
      edge.to = forward_target(node);
      if (g.explicit_p) {
        edge.p = {p_16[0][e] / 16.0, p_16[1][e] / 16.0};
      } else {
        edge.share = share_16[0] ? share_16[e] / 16.0 : 1.0 / edges;
      }
      g.edges.push_back(edge);
    }
    return g;
  }

  void make_groups(int i) {
    Node& node = task_.nodes[i];
    const int model = rng_.below(3);  // 0: model I, 1: model II, 2: model III
    const int groups = model == 2 ? 1 : rng_.between(model == 0 ? 1 : 2, 3);
    const auto node_failure = failure(i, rng_.chance(0.4));
    for (int gi = 0; gi < groups; ++gi) {
      const int edges = model == 0 ? 1 : model == 1 ? rng_.between(1, 3) : rng_.between(2, 4);
      Group g = group(i, edges);
      g.on_failure = rng_.chance(0.25) ? failure(i, rng_.chance(0.4)) : node_failure;
      const bool may_condition = gi > 0 || (o_.allow_infeasible && rng_.chance(0.5));
      if (o_.conditions && !switchable_.empty() && may_condition && rng_.chance(0.35)) g.when = condition();
      node.groups.push_back(std::move(g));
    }
    if (!o_.allow_infeasible) make_escape(i);
  }

  // Guarantees a proper policy under every plan: group 0 is always enabled and,
  // in every mode, either succeeds (moves forward) with positive probability
  // or ends the trial on failure.
  void make_escape(int i) {
    Node& node = task_.nodes[i];
    Group& g = node.groups[0];
    for (int m = 0; m < 2; ++m) {
      double p = 1.0;
      if (node.subtask >= 0) {
        const auto& module = task_.subtasks[node.subtask].modules[m];
        if (!module) continue;
        p = module->p;
      }
      double success = 0.0;
      for (const Edge& e : g.edges) success += g.explicit_p ? e.p[m] : p * e.share;
      if (success == 0.0) g.on_failure[m].goto_node = kNoNode;
    }
  }

  std::uint64_t seed_;
  Rng rng_;
  RandomTaskOptions o_;
  Task task_;
  std::vector<int> switchable_;
};

std::string number(double x) {
  char buffer[40];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, x);
    if (std::strtod(buffer, nullptr) == x) break;
  }
  return buffer;
}

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

class YamlWriter {
 public:
  explicit YamlWriter(const Task& task) : t_(task) {}

  std::string run() {
    out_ << "format: vap-task/1\n";
    out_ << "name: " << quoted(t_.name) << "\n";
    out_ << "cost_unit: " << quoted(t_.cost_unit) << "\n";
    out_ << "subtasks:\n";
    for (const Subtask& s : t_.subtasks) {
      out_ << "  - id: " << s.id << "\n";
      out_ << "    name: " << quoted(s.name) << "\n";
      if (!s.behavior.empty()) out_ << "    behavior: " << s.behavior << "\n";
      for (Mode m : {Mode::Autonomous, Mode::Manual}) {
        if (const auto& module = s.module(m)) {
          out_ << "    " << to_string(m) << ": {p: " << number(module->p) << ", cost: " << number(module->cost)
               << "}\n";
        }
      }
    }
    out_ << "graph:\n";
    out_ << "  start: " << t_.nodes[t_.start].id << "\n";
    out_ << "  goal: " << t_.nodes[t_.goal].id << "\n";
    out_ << "  nodes:\n";
    for (const Node& node : t_.nodes) write_node(node);
    return out_.str();
  }

 private:
  // The modes whose values matter at a node: both for a switchable subtask,
  // else one (for a node without a subtask the two entries are equal).
  std::vector<int> modes(const Node& node) const {
    if (node.subtask >= 0 && t_.subtasks[node.subtask].switchable()) return {0, 1};
    return {node.subtask >= 0 ? index_of(t_.subtasks[node.subtask].only_mode()) : 0};
  }
  bool per_mode(const Node& node, double a, double b) const { return modes(node).size() == 2 && a != b; }

  static bool same(const FailureTransition& a, const FailureTransition& b) {
    return a.cost == b.cost && a.goto_node == b.goto_node;
  }

  std::string transition(const FailureTransition& f) const {
    std::string s = "{cost: " + number(f.cost);
    if (f.goto_node != kNoNode) s += ", goto: " + t_.nodes[f.goto_node].id;
    return s + "}";
  }

  std::string failure(const Node& node, const std::array<FailureTransition, 2>& f) const {
    const std::vector<int> ms = modes(node);
    if (ms.size() == 1 || same(f[0], f[1])) return transition(f[ms[0]]);
    return "{autonomous: " + transition(f[0]) + ", manual: " + transition(f[1]) + "}";
  }

  bool same_failure(const Node& node, const std::array<FailureTransition, 2>& a,
                    const std::array<FailureTransition, 2>& b) const {
    for (int m : modes(node)) {
      if (!same(a[m], b[m])) return false;
    }
    return true;
  }

  std::string edge(const Node& node, const Group& g, const Edge& e, bool shares) const {
    std::string s = "to: " + t_.nodes[e.to].id;
    if (g.explicit_p) {
      const std::vector<int> ms = modes(node);
      s += per_mode(node, e.p[0], e.p[1]) ? ", p: {autonomous: " + number(e.p[0]) + ", manual: " + number(e.p[1]) + "}"
                                          : ", p: " + number(e.p[ms[0]]);
    } else if (shares) {
      s += ", share: " + number(e.share);
    }
    return s;
  }

  void write_node(const Node& node) {
    out_ << "    - id: " << node.id << "\n";
    if (node.subtask >= 0) out_ << "      subtask: " << t_.subtasks[node.subtask].id << "\n";
    if (node.groups.empty()) return;
    // The node default is the first group's failure; other groups override it
    // only where they differ.
    const auto& node_failure = node.groups[0].on_failure;
    out_ << "      next:\n";
    for (const Group& g : node.groups) {
      bool equal_split = true;
      for (const Edge& e : g.edges) equal_split = equal_split && e.share == 1.0 / static_cast<double>(g.edges.size());
      const bool shares = !g.explicit_p && !equal_split;
      std::vector<std::string> extra;
      if (!g.when.empty()) {
        std::string w = "when: {";
        for (std::size_t c = 0; c < g.when.size(); ++c) {
          w += (c ? ", " : "") + t_.subtasks[g.when[c].subtask].id + ": " + to_string(g.when[c].mode);
        }
        extra.push_back(w + "}");
      }
      if (!same_failure(node, g.on_failure, node_failure))
        extra.push_back("on_failure: " + failure(node, g.on_failure));
      if (g.edges.size() == 1) {
        out_ << "        - {" << edge(node, g, g.edges[0], shares);
        for (const std::string& x : extra) out_ << ", " << x;
        out_ << "}\n";
        continue;
      }
      out_ << "        - edges:\n";
      for (const Edge& e : g.edges) out_ << "            - {" << edge(node, g, e, shares) << "}\n";
      for (const std::string& x : extra) out_ << "          " << x << "\n";
    }
    out_ << "      on_failure: " << failure(node, node_failure) << "\n";
  }

  const Task& t_;
  std::ostringstream out_;
};

}  // namespace

Task random_task(std::uint64_t seed, const RandomTaskOptions& options) { return Generator(seed, options).run(); }

std::string to_yaml(const Task& task) { return YamlWriter(task).run(); }

}  // namespace vap::planner::testing
