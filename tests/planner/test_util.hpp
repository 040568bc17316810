// Small helpers shared by the planner tests.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "planner/session_stats.hpp"
#include "planner/task.hpp"
#include "planner/task_loader.hpp"

namespace vap::planner::testing {

// Evidence as the estimators give it: p = 1 - failures / n.
inline ModuleEstimate evidence(const std::string& subtask, Mode mode, int n, int failures, double cost,
                               double sd = std::numeric_limits<double>::quiet_NaN()) {
  ModuleEstimate e;
  e.subtask = subtask;
  e.mode = mode;
  e.n = n;
  e.failures = failures;
  e.p = 1.0 - static_cast<double>(failures) / n;
  e.cost = cost;
  e.cost_sd = sd;
  return e;
}

inline NodeEstimate node_evidence(const std::string& node, const std::string& subtask, Mode mode, int n, int failures) {
  NodeEstimate e;
  e.node = node;
  e.subtask = subtask;
  e.mode = mode;
  e.n = n;
  e.failures = failures;
  e.p = 1.0 - static_cast<double>(failures) / n;
  return e;
}

inline Task parse(const std::string& yaml) { return parse_task(yaml, "test.yaml"); }

// The text of a task file whose subtasks are `subtasks` (YAML list items, one
// a line, each ending in a newline) and whose graph runs from S to G through
// `nodes` (list items likewise, the goal G included). With no nodes, the text
// ends at "  nodes:" for the caller to go on.
inline std::string task_yaml(const std::string& subtasks, const std::string& nodes) {
  return "format: vap-task/1\nsubtasks:\n" + subtasks + "graph:\n  start: S\n  goal: G\n  nodes:\n" + nodes;
}

// One node of chain_yaml: it runs `subtask` and is named by that id in
// capitals (so no subtask may be called s or g).
struct ChainStep {
  std::string subtask;
  std::string on_failure = "";   // YAML flow text; none when empty
  std::string more_groups = "";  // after its group to the next step, e.g. ", {to: G, when: {a: manual}}"
};

// A task (see task_yaml) whose graph is the chain S -> steps in order -> G.
inline std::string chain_yaml(const std::string& subtasks, const std::vector<ChainStep>& steps) {
  auto id = [](std::string text) {
    for (char& c : text) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return text;
  };
  std::string nodes = "    - {id: S, next: [{to: " + (steps.empty() ? "G" : id(steps[0].subtask)) + "}]}\n";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const ChainStep& step = steps[i];
    const std::string next = i + 1 < steps.size() ? id(steps[i + 1].subtask) : "G";
    nodes += "    - {id: " + id(step.subtask) + ", subtask: " + step.subtask + ", next: [{to: " + next + "}" +
             step.more_groups + "]" + (step.on_failure.empty() ? "" : ", on_failure: " + step.on_failure) + "}\n";
  }
  return task_yaml(subtasks, nodes + "    - {id: G}\n");
}

// The bytes of a file ("" when it cannot be read).
inline std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The .yaml files directly inside `dir`, sorted.
inline std::vector<std::filesystem::path> yaml_files(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

#ifdef VAP_TEST_DATA_DIR
// data/good/every-feature.yaml: a valid task using every key of docs/task-files.md §2.
inline std::string every_feature_task() {
  return read_file(std::filesystem::path(VAP_TEST_DATA_DIR) / "good" / "every-feature.yaml");
}
#endif

// How a TaskError's message starts (docs/task-files.md §3): "FILE:LINE:COL: error: ".
inline std::string error_prefix(const std::string& file, int line, int column) {
  return file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": error: ";
}

// A test with a fresh temporary directory of its own, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  // The directory is named `prefix`-XXXXXX in the system's temporary directory.
  explicit TempDirTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix_ + "-XXXXXX")).string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  // Writes `bytes` to the file `name` in the directory; returns its path.
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string path = (dir_ / name).string();
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    EXPECT_TRUE(out.good());
    return path;
  }
  std::filesystem::path dir_;

 private:
  std::string prefix_;
};

// The plan running the named switchable subtasks autonomously, all others manually.
inline Plan plan_of(const Task& task, const std::vector<std::string>& autonomous) {
  std::vector<int> indices;
  for (const std::string& id : autonomous) {
    const int s = task.subtask_index(id);
    if (s < 0) throw std::invalid_argument("no subtask " + id);
    indices.push_back(s);
  }
  return plan_with_autonomous(task, indices);
}

// Plan number `mask` of the 2^K: bit b set runs switchable subtask b (file order) autonomously.
inline Plan plan_of_mask(const Task& task, std::uint64_t mask) {
  const std::vector<int> switchable = task.switchable();
  std::vector<int> autonomous;
  for (std::size_t b = 0; b < switchable.size(); ++b) {
    if (mask >> b & 1u) autonomous.push_back(switchable[b]);
  }
  return plan_with_autonomous(task, autonomous);
}

inline Plan random_plan(const Task& task, std::mt19937_64& rng) {
  return plan_of_mask(task, rng() & ((std::uint64_t{1} << task.switchable().size()) - 1));
}

inline Plan flipped(Plan plan, int subtask) {
  plan[subtask] = plan[subtask] == Mode::Autonomous ? Mode::Manual : Mode::Autonomous;
  return plan;
}

// Below this, a difference is rounding noise around an exact 0 (a linear
// solve over a loop cannot promise exact zeros, so relative error is moot).
constexpr double kZeroNoise = 1e-13;

// a and b agree to `tolerance` relative (or within kZeroNoise), or are both +inf.
inline ::testing::AssertionResult near_relative(double a, double b, double tolerance) {
  if (a == b) return ::testing::AssertionSuccess();
  const double d = std::fabs(a - b);
  if (std::isfinite(d) && (d <= tolerance * std::max(std::fabs(a), std::fabs(b)) || d <= kZeroNoise)) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << a << " and " << b << " differ by more than " << tolerance << " relative";
}

// a <= b within `tolerance` relative (+inf only below +inf).
inline ::testing::AssertionResult at_most(double a, double b, double tolerance) {
  if (a <= b || near_relative(a, b, tolerance)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " is above " << b;
}

}  // namespace vap::planner::testing
