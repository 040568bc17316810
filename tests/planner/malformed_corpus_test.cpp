// The malformed-input corpus (data/bad, one file per rule of docs/task-files.md §3)
// and generated hostile inputs: each must be rejected with a TaskError
// `FILE:LINE:COL: error: ...` pointing at the right place, both by the
// library and by the real vap-plan (exit code 2, the message on stderr).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "planner/task_loader.hpp"
#include "run_process.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

namespace fs = std::filesystem;
using testing::error_prefix;
using testing::run_vap_plan;

const fs::path kBadDir = fs::path(VAP_TEST_DATA_DIR) / "bad";

struct Expectation {
  int line = 0;
  int column = 0;
  std::string message;  // a substring of the error message
};

// Parses "# expect: LINE:COL: message" (the corpus files' first line).
bool parse_expectation(const std::string& first_line, Expectation& out) {
  const std::string prefix = "# expect: ";
  if (first_line.compare(0, prefix.size(), prefix) != 0) return false;
  std::size_t used = 0;
  const std::string rest = first_line.substr(prefix.size());
  try {
    out.line = std::stoi(rest, &used);
    if (used >= rest.size() || rest[used] != ':') return false;
    std::size_t used2 = 0;
    out.column = std::stoi(rest.substr(used + 1), &used2);
    used += 1 + used2;
  } catch (const std::exception&) {
    return false;
  }
  if (rest.compare(used, 2, ": ") != 0) return false;
  out.message = rest.substr(used + 2);
  return out.line > 0 && out.column > 0 && !out.message.empty();
}

std::string read_first_line(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);
  return line;
}

std::vector<std::string> corpus_files() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(kBadDir)) {
    if (entry.is_regular_file()) names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Checks a TaskError against where and what it must say.
::testing::AssertionResult rejected_as(const std::string& path, const Expectation& want) {
  try {
    load_task_file(path);
  } catch (const TaskError& e) {
    const std::string what = e.what();
    const std::string prefix = error_prefix(path, want.line, want.column);
    if (what.compare(0, prefix.size(), prefix) != 0) {
      return ::testing::AssertionFailure() << "message '" << what << "' does not start with '" << prefix << "'";
    }
    if (what.find(want.message) == std::string::npos) {
      return ::testing::AssertionFailure() << "message '" << what << "' lacks '" << want.message << "'";
    }
    if (e.file() != path || e.location().line != want.line || e.location().column != want.column) {
      return ::testing::AssertionFailure() << "TaskError fields disagree with its message: " << what;
    }
    return ::testing::AssertionSuccess();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw something other than a TaskError: " << e.what();
  }
  return ::testing::AssertionFailure() << "loaded without an error";
}

::testing::AssertionResult vap_plan_rejects(const std::string& path, const Expectation& want) {
  const auto r = run_vap_plan({path});
  if (r.timed_out) return ::testing::AssertionFailure() << "vap-plan did not finish in time";
  if (r.exit_code != 2) {
    return ::testing::AssertionFailure() << "exit code " << r.exit_code << " (signal " << r.signal
                                         << "), stderr: " << r.err;
  }
  if (!r.out.empty()) return ::testing::AssertionFailure() << "unexpected stdout: " << r.out;
  const std::string prefix = error_prefix(path, want.line, want.column);
  if (r.err.compare(0, prefix.size(), prefix) != 0 || r.err.find(want.message) == std::string::npos) {
    return ::testing::AssertionFailure() << "stderr '" << r.err << "' is not '" << prefix << "..." << want.message
                                         << "...'";
  }
  if (std::count(r.err.begin(), r.err.end(), '\n') != 1 || r.err.back() != '\n') {
    return ::testing::AssertionFailure() << "stderr is not one line: " << r.err;
  }
  return ::testing::AssertionSuccess();
}

// One file per rule of docs/task-files.md §3 (and a few more): removing or renaming a
// file fails here.
TEST(MalformedCorpus, HoldsOneFilePerRule) {
  const std::vector<std::string> rules = {
      "yaml-syntax-error",      "yaml-syntax-tab-indent",  "format-wrong",          "format-missing",
      "node-unknown-subtask",   "subtask-duplicate-id",    "node-duplicate-id",     "to-unknown-node",
      "goto-unknown-node",      "p-above-one",             "p-below-zero",          "p-nan",
      "cost-negative",          "cost-nan",                "cost-infinite",         "shares-not-summing",
      "mixed-share-explicit",   "explicit-p-above-one",    "success-cycle",         "goal-with-next",
      "start-missing",          "goal-missing",            "start-unknown-node",    "goal-unknown-node",
      "when-unknown-subtask",   "when-unknown-mode",       "when-never-matches",    "id-invalid-characters",
      "id-leading-digit",       "key-unknown",             "key-duplicate",         "type-list-for-mapping",
      "type-string-for-number", "type-mapping-for-list",   "next-empty",            "next-missing",
      "empty-comment-only",     "nesting-too-deep",        "aliases-billion-laughs", "aliases-expansion",
      "alias-unknown-anchor",   "second-document",         "utf8-invalid",
  };
  const std::vector<std::string> files = corpus_files();
  const std::set<std::string> present(files.begin(), files.end());
  for (const std::string& rule : rules) EXPECT_TRUE(present.count(rule + ".yaml")) << rule;
  EXPECT_GE(files.size(), rules.size());
}

class CorpusFile : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    path_ = (kBadDir / GetParam()).string();
    ASSERT_TRUE(parse_expectation(read_first_line(path_), want_))
        << path_ << " must start with '# expect: LINE:COL: message'";
  }
  std::string path_;
  Expectation want_;
};

TEST_P(CorpusFile, LoaderPointsAtTheError) { EXPECT_TRUE(rejected_as(path_, want_)); }

TEST_P(CorpusFile, VapPlanExitsWithCode2) { EXPECT_TRUE(vap_plan_rejects(path_, want_)); }

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = fs::path(info.param).stem().string();
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

INSTANTIATE_TEST_SUITE_P(Bad, CorpusFile, ::testing::ValuesIn(corpus_files()), test_name);

TEST(MalformedCorpus, ExpectationLinesAreParsedStrictly) {
  Expectation e;
  EXPECT_TRUE(parse_expectation("# expect: 12:3: 'graph' needs 'goal'", e));
  EXPECT_EQ(e.line, 12);
  EXPECT_EQ(e.column, 3);
  EXPECT_EQ(e.message, "'graph' needs 'goal'");
  EXPECT_FALSE(parse_expectation("# expect: 12: no column", e));
  EXPECT_FALSE(parse_expectation("# expect: 0:1: zero line", e));
  EXPECT_FALSE(parse_expectation("format: vap-task/1", e));
}

// Generated inputs: written into a fresh temporary directory per test.
class GeneratedInput : public testing::TempDirTest {
 protected:
  GeneratedInput() : TempDirTest("vap-malformed") {}
  void expect_rejected(const std::string& name, const std::string& bytes, const Expectation& want) {
    const std::string path = write(name, bytes);
    EXPECT_TRUE(rejected_as(path, want)) << name;
    EXPECT_TRUE(vap_plan_rejects(path, want)) << name;
  }
};

const std::string kValidTask = testing::task_yaml("  - id: a\n    manual: {p: 0.5, cost: 1}\n",
                                                  "    - {id: S, next: [{to: n}]}\n"
                                                  "    - {id: n, subtask: a, next: [{to: G}]}\n"
                                                  "    - {id: G}\n");

TEST_F(GeneratedInput, EmptyFile) { expect_rejected("empty.yaml", "", {1, 1, "the file is empty"}); }

TEST_F(GeneratedInput, WhitespaceOnly) { expect_rejected("blank.yaml", "\n  \n\n", {1, 1, "the file is empty"}); }

TEST_F(GeneratedInput, BinaryJunkWithNul) {
  // A line of text, then bytes of every kind: invalid UTF-8 before the NUL
  // would be reported first, so the junk starts with the NUL.
  std::string junk = "format: vap-task/1\nname: ";
  junk += std::string("\0\xff\xfe\x80\xc0\xaf\x01\x7f", 8);
  for (int i = 0; i < 256; ++i) junk += static_cast<char>(i);
  expect_rejected("junk.bin", junk, {2, 7, "binary data (a NUL byte)"});
}

TEST_F(GeneratedInput, InvalidUtf8) {
  // An overlong encoding of '/', a lone continuation byte, a surrogate, a
  // truncated sequence: each rejected where it starts.
  const std::vector<std::pair<std::string, int>> cases = {
      {"\xc0\xaf", 0xC0}, {"\x80", 0x80}, {"\xed\xa0\x80", 0xED}, {"\xe2\x82", 0xE2}, {"\xf5\x80\x80\x80", 0xF5}};
  int i = 0;
  for (const auto& [bytes, first] : cases) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02X", first);
    expect_rejected("utf8-" + std::to_string(i++) + ".yaml", "format: vap-task/1\nname: ab" + bytes + "\n",
                    {2, 9, std::string("invalid UTF-8 (byte ") + hex + ")"});
  }
}

TEST_F(GeneratedInput, ValidUtf8AndByteOrderMarkAreAccepted) {
  const std::string path = write("utf8.yaml", "\xef\xbb\xbfname: \"caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\xa4\x96\"\n" + kValidTask);
  const Task task = load_task_file(path);
  EXPECT_EQ(task.name, "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\xa4\x96");
  // The byte order mark takes no column (as in yaml-cpp's marks).
  expect_rejected("bom.yaml", "\xef\xbb\xbf" "format: vap-task/9\n", {1, 9, "unsupported format"});
}

TEST_F(GeneratedInput, DeeplyNestedFlowLists) {
  // 100000 '[': yaml-cpp stops at its depth limit; the error points at the
  // deepest list it accepted (yaml-cpp counts two levels per top-level '[').
  expect_rejected("deep.yaml", std::string(100000, '['), {1, 250, "YAML nesting too deep"});
}

TEST_F(GeneratedInput, DeeplyNestedMappings) {
  std::string text = "format: vap-task/1\nname: ";
  for (int i = 0; i < 100000; ++i) text += "{a: ";
  // Under a mapping key yaml-cpp counts one level per '{': the 498th.
  expect_rejected("deep-maps.yaml", text, {2, 7 + 4 * 497, "YAML nesting too deep"});
}

TEST_F(GeneratedInput, DeeplyNestedBlockLists) {
  std::string text;
  for (int i = 0; i < 20000; ++i) text += "- ";
  expect_rejected("deep-block.yaml", text, {1, 997, "YAML nesting too deep"});
}

std::string amplified_edges(int n) {
  std::string text =
      "format: vap-task/1\nsubtasks: [{id: a, manual: {p: 0.5, cost: 1}}]\n"
      "graph:\n  start: S\n  goal: G\n  nodes:\n    - {id: S, next: [{to: n}]}\n"
      "    - id: n\n      subtask: a\n      next: [&g {edges: [&e {to: G}";
  for (int i = 1; i < n; ++i) text += ", *e";
  text += "]}";
  for (int i = 1; i < n; ++i) text += ", *g";
  text += "]\n    - {id: G}\n";
  return text;
}

TEST_F(GeneratedInput, AliasesExpandingQuadratically) {
  // 64 KB that would expand to 8000 groups of 8000 edges each (64 million
  // edges): stopped by the loader's budget after reading twice the file's
  // size, quickly and in little memory. It points at the aliased edge.
  expect_rejected("amplified.yaml", amplified_edges(8000),
                  {10, 34, "the task's aliases expand its text to over twice the file's size"});
}

TEST_F(GeneratedInput, AliasesExpandingPastTheNodeLimit) {
  // The same with a long comment, so that the text budget outlasts the node
  // budget (2 nodes and 1 byte per edge): stopped at 1000000 nodes.
  const std::string text = amplified_edges(8000) + "#" + std::string(600000, 'x') + "\n";
  // It points at the aliased edge mapping, whose mark is its anchor `&e`.
  expect_rejected("amplified-nodes.yaml", text, {10, 26, "the task's aliases expand it to more than 1000000 YAML nodes"});
}

TEST_F(GeneratedInput, AliasesWithinTheBudgetAreAccepted) {
  // Anchors for a shared on_failure and a shared group are ordinary YAML.
  const std::string path = write("anchors.yaml",
                                 "format: vap-task/1\n"
                                 "subtasks:\n"
                                 "  - {id: a, autonomous: {p: 0.9, cost: 1}, manual: {p: 0.8, cost: 2}}\n"
                                 "graph:\n  start: S\n  goal: G\n  nodes:\n"
                                 "    - {id: S, next: [&to_n {to: n}]}\n"
                                 "    - {id: n, subtask: a, next: [{to: G}], on_failure: &reset {cost: 3, goto: S}}\n"
                                 "    - {id: m, subtask: a, next: [{to: G}], on_failure: *reset}\n"
                                 "    - {id: G}\n");
  const Task task = load_task_file(path);
  ASSERT_EQ(task.nodes.size(), 4u);
  EXPECT_EQ(task.nodes[2].groups[0].on_failure[0].cost, 3.0);
  EXPECT_EQ(task.nodes[2].groups[0].on_failure[0].goto_node, 0);
}

TEST_F(GeneratedInput, TooManyYamlNodes) {
  // 2 MB of one flow list: more nodes than kMaxYamlNodes, rejected by the
  // event scan before yaml-cpp builds its (much larger) tree.
  std::string text = "format: vap-task/1\nname: [";
  for (std::size_t i = 0; i < kMaxYamlNodes + 10; ++i) text += "1,";
  text += "1]\n";
  // Before the list's items come 5 nodes (the root mapping, format's key and
  // value, name's key, the list), so item kMaxYamlNodes - 4 is one too many;
  // item j starts at column 8 + 2 (j - 1).
  const int column = 8 + 2 * (static_cast<int>(kMaxYamlNodes) - 4 - 1);
  expect_rejected("many-nodes.yaml", text, {2, column, "more than 1000000 YAML nodes"});
}

TEST_F(GeneratedInput, OversizedFile) {
  // One byte over 16 MiB of otherwise harmless comment.
  std::string text = kValidTask + "#";
  text.resize(kMaxTaskFileBytes + 1, 'x');
  expect_rejected("huge.yaml", text, {1, 1, "over the limit of 16777216 bytes (16 MiB)"});
  EXPECT_THROW(parse_task(text, "huge.yaml"), TaskError);
}

TEST_F(GeneratedInput, FileOfExactlyTheLimitLoads) {
  std::string text = kValidTask + "#";
  text.resize(kMaxTaskFileBytes, 'x');
  const std::string path = write("limit.yaml", text);
  EXPECT_EQ(load_task_file(path).nodes.size(), 3u);
  const auto r = run_vap_plan({path, "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(GeneratedInput, MissingFile) {
  const std::string path = (dir_ / "absent.yaml").string();
  EXPECT_TRUE(rejected_as(path, {1, 1, "cannot open the file"}));
  EXPECT_TRUE(vap_plan_rejects(path, {1, 1, "cannot open the file"}));
}

TEST_F(GeneratedInput, DirectoryInsteadOfAFile) {
  const std::string path = dir_.string();
  const auto r = run_vap_plan({path});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err.rfind(path + ":1:1: error: ", 0), 0u) << r.err;
  EXPECT_THROW(load_task_file(path), TaskError);
}

}  // namespace
}  // namespace vap::planner
