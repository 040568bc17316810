// Seeded, deterministic mutation test of the loader: valid task texts (the
// bundled examples, with and without their comments, data/good and one written
// here) mutated by byte flips, deletions, YAML metacharacters, line duplication
// and swaps, number replacement, id renames and truncation. Each mutant must
// either load (and then analyse to costs >= 0 or +inf, never NaN) or be
// rejected by a TaskError pointing inside the file; anything else fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <string>
#include <vector>

#include "planner/task_loader.hpp"
#include "task_invariants.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

constexpr std::uint64_t kSeed = 0x7a5c'0001'2024'0601ull;
constexpr int kMutants = 12000;
constexpr int kExactLimit = 6;

// splitmix64: the same sequence on every platform (std distributions are not).
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(next() % n); }
  template <class T, std::size_t N>
  const T& pick(const T (&items)[N]) {
    return items[below(N)];
  }
};

// Flow style, anchors and aliases: a seed besides data/good/every-feature.yaml
// (every feature of docs/task-files.md §2 in block style) and the bundled examples.
const char* const kFlowStyle = R"(format: vap-task/1
subtasks: [{id: a, autonomous: {p: 0.9, cost: 1}, manual: {p: 0.8, cost: 2}},
           {id: b, autonomous: {p: 0.3, cost: 1}, manual: {p: 0.95, cost: 4}},
           {id: c, autonomous: {p: 1, cost: 0}}]
graph: {start: S, goal: G, nodes: [
  {id: S, next: [&to_a {to: na}]},
  {id: na, subtask: a, next: [{to: nb}, {to: nc, when: {b: autonomous}}], on_failure: &reset {cost: 3, goto: S}},
  {id: nb, subtask: b, next: [{to: nc}], on_failure: *reset},
  {id: nc, subtask: c, next: [{to: G}], on_failure: {cost: 1, goto: nc}},
  {id: G}]}
)";

std::string strip_comment_lines(const std::string& text) {
  std::string out;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size() - 1;
    const std::string line = text.substr(start, end - start + 1);
    const std::size_t first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] != '#') out += line;
    start = end + 1;
  }
  return out;
}

std::vector<std::string> seeds() {
  std::vector<std::string> out = {testing::every_feature_task(), kFlowStyle};
  for (const auto& path : testing::yaml_files(VAP_TASKS_DIR)) {
    const std::string text = testing::read_file(path);
    out.push_back(text);
    out.push_back(strip_comment_lines(text));
  }
  return out;
}

std::vector<std::pair<std::size_t, std::size_t>> lines_of(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> lines;  // start, length with '\n'
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    end = end == std::string::npos ? text.size() : end + 1;
    lines.emplace_back(start, end - start);
    start = end;
  }
  return lines;
}

bool id_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; }

// Identifier-like words (ids, keys, modes) as start, length.
std::vector<std::pair<std::size_t, std::size_t>> words_of(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> words;
  for (std::size_t i = 0; i < text.size();) {
    if (std::isalpha(static_cast<unsigned char>(text[i])) || text[i] == '_') {
      std::size_t j = i;
      while (j < text.size() && id_char(text[j])) ++j;
      words.emplace_back(i, j - i);
      i = j;
    } else {
      ++i;
    }
  }
  return words;
}

// Numbers as start, length.
std::vector<std::pair<std::size_t, std::size_t>> numbers_of(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> numbers;
  for (std::size_t i = 0; i < text.size();) {
    const bool starts = std::isdigit(static_cast<unsigned char>(text[i])) && (i == 0 || !id_char(text[i - 1]));
    if (starts) {
      std::size_t j = i;
      while (j < text.size() && (std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '.' || text[j] == 'e')) ++j;
      numbers.emplace_back(i, j - i);
      i = j;
    } else {
      ++i;
    }
  }
  return numbers;
}

enum class Op { FlipBit, Delete, InsertMeta, DuplicateLine, SwapLines, ReplaceNumber, RenameId, Truncate, kCount };

void mutate(std::string& text, Rng& rng, Op op) {
  static const char* const kMeta[] = {"[", "]", "{", "}", ":", ",", "-", "#", "&", "*", "!", "|", ">", "'", "\"",
                                      "%", "@", "`", "?", " ", "\n", "\t", "- ", ": ", "&a ", "*a", "---\n", "? ",
                                      "\\", "\r\n", "&x [", "*x", "!!str ", "<<: ", "\xc3\xa9", "\xff"};
  static const char* const kNumbers[] = {".nan", "-1", "1e308", "2", "0", "-0", ".inf", "-.inf", "1e-320",
                                         "0.5",  "1.0000001", "NaN", "1e400", "0x1", "", "1_0", "+1"};
  static const char* const kNames[] = {"x", "renamed", "S", "G", "n_select", "9bad", "a.b", "autonomous", "manual",
                                       "", "format", "id", "next", "to", "goto", "edges", "when", "_", "a-b"};
  if (text.empty() && op != Op::InsertMeta) op = Op::InsertMeta;
  switch (op) {
    case Op::FlipBit: {
      const std::size_t i = rng.below(text.size());
      text[i] = static_cast<char>(text[i] ^ (1 << rng.below(8)));
      break;
    }
    case Op::Delete:
      text.erase(rng.below(text.size()), 1 + rng.below(16));
      break;
    case Op::InsertMeta:
      text.insert(rng.below(text.size() + 1), rng.pick(kMeta));
      break;
    case Op::DuplicateLine: {
      const auto lines = lines_of(text);
      const auto [start, length] = lines[rng.below(lines.size())];
      text.insert(start, text.substr(start, length));
      break;
    }
    case Op::SwapLines: {
      const auto lines = lines_of(text);
      std::size_t a = rng.below(lines.size()), b = rng.below(lines.size());
      if (a > b) std::swap(a, b);
      if (a == b) break;
      const std::string la = text.substr(lines[a].first, lines[a].second);
      const std::string lb = text.substr(lines[b].first, lines[b].second);
      text.replace(lines[b].first, lines[b].second, la);
      text.replace(lines[a].first, lines[a].second, lb);
      break;
    }
    case Op::ReplaceNumber: {
      const auto numbers = numbers_of(text);
      if (numbers.empty()) break;
      const auto [start, length] = numbers[rng.below(numbers.size())];
      text.replace(start, length, rng.pick(kNumbers));
      break;
    }
    case Op::RenameId: {
      const auto words = words_of(text);
      if (words.empty()) break;
      const auto [start, length] = words[rng.below(words.size())];
      const std::string from = text.substr(start, length);
      const std::string to = rng.below(3) == 0 ? from + "_" + std::to_string(rng.below(10)) : rng.pick(kNames);
      if (rng.below(2) == 0) {
        text.replace(start, length, to);  // one occurrence: usually a dangling reference
      } else {
        // Every whole-word occurrence: often a consistent rename that stays valid.
        std::string out;
        std::size_t last = 0;
        for (const auto& [s, n] : words) {
          if (text.compare(s, n, from) != 0 || n != from.size()) continue;
          out.append(text, last, s - last);
          out += to;
          last = s + n;
        }
        out.append(text, last, std::string::npos);
        text = out;
      }
      break;
    }
    case Op::Truncate:
      text.resize(rng.below(text.size()));
      break;
    case Op::kCount:
      break;
  }
}

// Where an error may point: a line of the text (or the one just after a final
// newline) and a column at most one past that line's end.
bool location_inside(const std::string& text, SourceLocation at) {
  if (at.line < 1 || at.column < 1) return false;
  const std::size_t bom = text.compare(0, 3, "\xef\xbb\xbf") == 0 ? 3 : 0;
  int line = 1;
  std::size_t start = bom;
  for (std::size_t i = bom; i < text.size() && line < at.line; ++i) {
    if (text[i] == '\n') {
      ++line;
      start = i + 1;
    }
  }
  if (line != at.line) return false;
  std::size_t end = text.find('\n', start);
  if (end == std::string::npos) end = text.size();
  return static_cast<std::size_t>(at.column) <= end - start + 1;
}

TEST(Mutation, SeedsAreValidTasks) {
  const auto all = seeds();
  ASSERT_GE(all.size(), 2u + 2u * 6u);
  for (const std::string& text : all) {
    Task task;
    ASSERT_NO_THROW(task = parse_task(text, "seed.yaml")) << text.substr(0, 200);
    EXPECT_EQ(testing::check_task_invariants(task, kExactLimit), "");
  }
}

TEST(Mutation, LocationCheckIsStrict) {
  EXPECT_TRUE(location_inside("ab\ncd\n", {2, 3}));
  EXPECT_TRUE(location_inside("ab\ncd\n", {3, 1}));
  EXPECT_FALSE(location_inside("ab\ncd\n", {2, 4}));
  EXPECT_FALSE(location_inside("ab\ncd\n", {4, 1}));
  EXPECT_FALSE(location_inside("ab", {0, 1}));
}

TEST(Mutation, MutantsLoadOrFailWithALocation) {
  const auto all = seeds();
  Rng rng{kSeed};
  int accepted = 0, rejected = 0, failures = 0;
  std::vector<int> per_op(static_cast<int>(Op::kCount), 0);
  for (int i = 0; i < kMutants && failures < 10; ++i) {
    std::string text = all[static_cast<std::size_t>(i) % all.size()];
    const int ops = 1 + static_cast<int>(rng.below(3));
    for (int k = 0; k < ops; ++k) {
      const Op op = static_cast<Op>(rng.below(static_cast<std::size_t>(Op::kCount)));
      ++per_op[static_cast<int>(op)];
      mutate(text, rng, op);
    }
    try {
      const Task task = parse_task(text, "mutant.yaml");
      ++accepted;
      const std::string broken = testing::check_task_invariants(task, kExactLimit);
      if (!broken.empty()) {
        ++failures;
        ADD_FAILURE() << "mutant " << i << " loads but " << broken << "\n--- text ---\n" << text;
      }
    } catch (const TaskError& e) {
      ++rejected;
      const std::string prefix = testing::error_prefix("mutant.yaml", e.location().line, e.location().column);
      if (!location_inside(text, e.location()) || std::string(e.what()).rfind(prefix, 0) != 0 || e.message().empty()) {
        ++failures;
        ADD_FAILURE() << "mutant " << i << ": error outside the file or badly formed: " << e.what()
                      << "\n--- text ---\n" << text;
      }
    } catch (const std::exception& e) {
      ++failures;
      ADD_FAILURE() << "mutant " << i << " threw a non-TaskError: " << e.what() << "\n--- text ---\n" << text;
    }
  }
  EXPECT_EQ(accepted + rejected, kMutants);
  // The mix must exercise both paths, and every kind of mutation.
  EXPECT_GE(accepted, kMutants / 20) << "too few mutants load: the analysis path is barely tested";
  EXPECT_GE(rejected, kMutants / 2);
  for (int n : per_op) EXPECT_GE(n, kMutants / 10);
  std::printf("[ mutation ] %d mutants: %d loaded, %d rejected\n", kMutants, accepted, rejected);
}

}  // namespace
}  // namespace vap::planner
