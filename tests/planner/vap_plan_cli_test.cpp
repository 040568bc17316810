// The real vap-plan executable (docs/task-files.md §10): options, exit codes, the
// JSON schema (checked with a strict JSON parser written here) and the text
// table. Costs are checked against values worked out by hand for a small task.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "planner/analysis.hpp"
#include "planner/task_loader.hpp"
#include "run_process.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

namespace fs = std::filesystem;
using testing::ProcessResult;

// ---- A strict JSON parser (RFC 8259): no trailing commas, no NaN, no
// leading zeros, no duplicate keys, valid escapes and UTF-8, nothing after
// the value. Object keys keep their order.
struct Json {
  enum class Type { Null, Bool, Number, String, Array, Object } type = Type::Null;
  bool boolean = false;
  double number = 0.0;
  std::string text;
  std::vector<Json> items;
  std::vector<std::pair<std::string, Json>> members;

  bool is_null() const { return type == Type::Null; }
  const Json& operator[](const std::string& key) const {
    for (const auto& [k, v] : members) {
      if (k == key) return v;
    }
    throw std::runtime_error("no key " + key);
  }
  const Json& operator[](std::size_t i) const { return items.at(i); }
  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    for (const auto& m : members) out.push_back(m.first);
    return out;
  }
  std::vector<std::string> strings() const {
    std::vector<std::string> out;
    for (const Json& j : items) out.push_back(j.text);
    return out;
  }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : s_(text) {}
  Json parse() {
    Json v = value(0);
    space();
    if (i_ != s_.size()) fail("text after the value");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("invalid JSON at byte " + std::to_string(i_) + ": " + what);
  }
  void space() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool eat(char c) {
    space();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  bool literal(const char* word) {
    const std::string w(word);
    if (s_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  Json value(int depth) {
    if (depth > 64) fail("nested too deeply");
    space();
    if (i_ >= s_.size()) fail("unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.type = Json::Type::Object;
      std::set<std::string> seen;
      if (eat('}')) return v;
      do {
        space();
        if (i_ >= s_.size() || s_[i_] != '"') fail("expected a key");
        std::string key = string();
        if (!seen.insert(key).second) fail("duplicate key " + key);
        expect(':');
        v.members.emplace_back(key, value(depth + 1));
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      ++i_;
      v.type = Json::Type::Array;
      if (eat(']')) return v;
      do {
        v.items.push_back(value(depth + 1));
      } while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.type = Json::Type::String;
      v.text = string();
    } else if (literal("true")) {
      v.type = Json::Type::Bool;
      v.boolean = true;
    } else if (literal("false")) {
      v.type = Json::Type::Bool;
    } else if (literal("null")) {
      v.type = Json::Type::Null;
    } else {
      v.type = Json::Type::Number;
      v.number = number();
    }
    return v;
  }
  double number() {
    const std::size_t start = i_;
    auto digits = [&] {
      const std::size_t from = i_;
      while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') ++i_;
      return i_ - from;
    };
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    if (i_ < s_.size() && s_[i_] == '0') {
      ++i_;
    } else if (digits() == 0) {
      fail("expected a value");
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (digits() == 0) fail("digits after '.'");
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      if (digits() == 0) fail("digits in the exponent");
    }
    return std::strtod(s_.substr(start, i_ - start).c_str(), nullptr);
  }
  std::string string() {
    ++i_;  // the opening quote
    std::string out;
    while (true) {
      if (i_ >= s_.size()) fail("unterminated string");
      const auto c = static_cast<unsigned char>(s_[i_]);
      if (c == '"') {
        ++i_;
        return out;
      }
      if (c < 0x20) fail("control character in a string");
      if (c == '\\') {
        if (++i_ >= s_.size()) fail("unterminated escape");
        const char e = s_[i_++];
        switch (e) {
          case '"': out += '"'; break;
          case '\\': out += '\\'; break;
          case '/': out += '/'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'n': out += '\n'; break;
          case 'r': out += '\r'; break;
          case 't': out += '\t'; break;
          case 'u': {
            if (i_ + 4 > s_.size()) fail("short \\u escape");
            for (int k = 0; k < 4; ++k) {
              if (!std::isxdigit(static_cast<unsigned char>(s_[i_ + k]))) fail("bad \\u escape");
            }
            const unsigned code = static_cast<unsigned>(std::stoul(s_.substr(i_, 4), nullptr, 16));
            i_ += 4;
            if (code < 0x80) {
              out += static_cast<char>(code);
            } else {
              out += "?";  // enough for these tests
            }
            break;
          }
          default: fail("bad escape");
        }
        continue;
      }
      // UTF-8: the lead byte decides the length, continuations are 10xxxxxx.
      std::size_t length = c < 0x80 ? 1 : (c >= 0xC2 && c <= 0xDF) ? 2 : (c >= 0xE0 && c <= 0xEF) ? 3
                                                                    : (c >= 0xF0 && c <= 0xF4) ? 4 : 0;
      if (length == 0 || i_ + length > s_.size()) fail("invalid UTF-8");
      for (std::size_t k = 1; k < length; ++k) {
        if ((static_cast<unsigned char>(s_[i_ + k]) & 0xC0) != 0x80) fail("invalid UTF-8");
      }
      out.append(s_, i_, length);
      i_ += length;
    }
  }

  const std::string& s_;
  std::size_t i_ = 0;
};

Json parse_json(const std::string& text) { return JsonParser(text).parse(); }

TEST(StrictJson, RejectsWhatIsNotJson) {
  for (const char* bad : {"", "{", "{\"a\": 1,}", "[1,]", "NaN", "{\"a\": NaN}", "01", "1.", "{\"a\": 1, \"a\": 2}",
                          "\"a\tb\"", "{} x", "{'a': 1}", "[1 2]", "\"\\x\"", "-", "inf", "\"\xff\""}) {
    EXPECT_THROW(parse_json(bad), std::runtime_error) << bad;
  }
  const Json j = parse_json(R"( {"a": [1, -2.5e3, true, false, null], "b": "x\"\u0041"} )");
  EXPECT_EQ(j.keys(), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(j["a"][1].number, -2500.0);
  EXPECT_TRUE(j["a"][4].is_null());
  EXPECT_EQ(j["b"].text, "x\"A");
}

// ---- The task used below, with costs worked out by hand.
//
// c autonomous dead-ends at n_c (its only group needs c manual), so every plan
// with c autonomous is infeasible. With c manual: E(n_c) = 3 and
// E(n_b) = 1 + 0.5 * 3 = 2.5 (b's failure ends the trial at cost 0).
// a autonomous: S has one group, E(S) = E(n_a) = 1 + 0.9 * 2.5 + 0.1 * (1 + E(S)),
//   so E(S) = 3.35 / 0.9 = 3.7222...
// a manual: S may go straight to n_b, E(S) = min(E(n_a), 2.5) = 2.5 with
//   E(n_a) = 2 + 0.8 * 2.5 + 0.2 * (1 + 2.5) = 4.7.
const char* const kTask = R"(format: vap-task/1
name: cli-test
cost_unit: s
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.8, cost: 2}
  - id: b
    manual: {p: 0.5, cost: 1}
  - id: c
    autonomous: {p: 1, cost: 4}
    manual: {p: 1, cost: 3}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_a}, {to: n_b, when: {a: manual}}]
    - id: n_a
      subtask: a
      next: [{to: n_b}]
      on_failure: {cost: 1, goto: S}
    - id: n_b
      subtask: b
      next: [{to: n_c}]
    - id: n_c
      subtask: c
      next: [{to: G, when: {c: manual}}]
    - id: G
)";
constexpr double kAAutonomous = 3.35 / 0.9;
constexpr double kAllManual = 2.5;

class VapPlan : public testing::TempDirTest {
 protected:
  VapPlan() : TempDirTest("vap-cli") {}
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(TempDirTest::SetUp());
    task_ = write("task.yaml", kTask);
  }
  static ProcessResult run(const std::vector<std::string>& args) {
    ProcessResult r = testing::run_vap_plan(args);
    EXPECT_FALSE(r.timed_out);
    return r;
  }
  // Runs with arguments that must be refused: exit 2, one message on stderr.
  static void expect_usage_error(const std::vector<std::string>& args, const std::string& message) {
    const ProcessResult r = run(args);
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 2) << joined << r.err;
    EXPECT_TRUE(r.out.empty()) << joined << r.out;
    EXPECT_NE(r.err.find(message), std::string::npos) << joined << ": stderr was " << r.err;
  }
  static Json run_json(const std::vector<std::string>& args) {
    const ProcessResult r = run(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    try {
      return parse_json(r.out);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what() << "\n" << r.out;
      return Json{};
    }
  }
  std::string task_;
};

TEST_F(VapPlan, HelpMentionsEveryOption) {
  for (const char* flag : {"--help", "-h"}) {
    const ProcessResult r = run({flag});
    EXPECT_EQ(r.exit_code, 0) << flag;
    EXPECT_TRUE(r.err.empty());
    for (const char* option : {"--json", "--eval", "--exact-limit", "--no-exact", "--help", "-h", "TASK.yaml"}) {
      EXPECT_NE(r.out.find(option), std::string::npos) << option;
    }
    EXPECT_NE(r.out.find("Exit codes: 0"), std::string::npos);
  }
}

TEST_F(VapPlan, BadArgumentsExitWith2) {
  expect_usage_error({}, "no task file given");
  expect_usage_error({task_, "--frobnicate"}, "unknown option '--frobnicate'");
  expect_usage_error({task_, task_}, "one task file only");
  for (const char* limit : {"abc", "-1", "63", "5x", "", "1e1", "99999999999"}) {
    expect_usage_error({task_, "--exact-limit", limit}, "--exact-limit must be a whole number from 0 to 62");
  }
  expect_usage_error({task_, "--exact-limit"}, "--exact-limit needs a value");
  expect_usage_error({task_, "--eval"}, "--eval needs a value");
  expect_usage_error({task_, "--eval", "a=manual", "--eval", "c=manual"}, "--eval given twice");
}

TEST_F(VapPlan, MissingFileExitsWith2AndNamesIt) {
  const std::string missing = (dir_ / "nope.yaml").string();
  const ProcessResult r = run({missing, "--json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(r.err, missing + ":1:1: error: cannot open the file\n");
}

TEST_F(VapPlan, BadEvalPlansExitWith2) {
  expect_usage_error({task_, "--eval", "zz=manual"}, "--eval: unknown subtask 'zz'");
  expect_usage_error({task_, "--eval", "a=auto"}, "--eval: mode of 'a' must be autonomous or manual, got 'auto'");
  expect_usage_error({task_, "--eval", "b=autonomous"}, "--eval: subtask 'b' has no autonomous module");
  expect_usage_error({task_, "--eval", "a"}, "'a' is not id=autonomous or id=manual");
  expect_usage_error({task_, "--eval", "a=manual,a=autonomous"}, "subtask 'a' named twice");
}

TEST_F(VapPlan, JsonHasExactlyTheSchemaKeys) {
  const Json j = run_json({task_, "--json"});
  ASSERT_EQ(j.type, Json::Type::Object);
  EXPECT_EQ(j.keys(), (std::vector<std::string>{"format", "task", "cost_unit", "switchable", "all_manual",
                                                  "all_autonomous", "vap", "vap_plus", "exact"}));
  EXPECT_EQ(j["format"].text, "vap-plan/1");
  EXPECT_EQ(j["task"].text, "cli-test");
  EXPECT_EQ(j["cost_unit"].text, "s");
  EXPECT_EQ(j["switchable"].strings(), (std::vector<std::string>{"a", "c"}));  // file order; b is fixed
  EXPECT_EQ(j["all_manual"].keys(), (std::vector<std::string>{"expected_cost"}));
  EXPECT_DOUBLE_EQ(j["all_manual"]["expected_cost"].number, kAllManual);
  EXPECT_EQ(j["all_autonomous"].keys(), (std::vector<std::string>{"expected_cost"}));
  EXPECT_TRUE(j["all_autonomous"]["expected_cost"].is_null());  // c autonomous dead-ends

  const Json& vap = j["vap"];
  EXPECT_EQ(vap.keys(), (std::vector<std::string>{"ranking", "levels"}));
  EXPECT_EQ(vap["ranking"].strings(), (std::vector<std::string>{"c", "a"}));  // by autonomous p: 1 > 0.9
  ASSERT_EQ(vap["levels"].items.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const Json& l = vap["levels"][k];
    EXPECT_EQ(l.keys(), (std::vector<std::string>{"level", "autonomous", "expected_cost"}));
    EXPECT_EQ(l["level"].number, static_cast<double>(k));
  }
  EXPECT_DOUBLE_EQ(vap["levels"][0]["expected_cost"].number, kAllManual);
  EXPECT_EQ(vap["levels"][1]["autonomous"].strings(), (std::vector<std::string>{"c"}));
  EXPECT_TRUE(vap["levels"][1]["expected_cost"].is_null());
  EXPECT_EQ(vap["levels"][2]["autonomous"].strings(), (std::vector<std::string>{"a", "c"}));  // file order

  const Json& plus = j["vap_plus"];
  EXPECT_EQ(plus.keys(), (std::vector<std::string>{"levels", "optimal_level", "convex"}));
  ASSERT_EQ(plus["levels"].items.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(plus["levels"][k].keys(), (std::vector<std::string>{"level", "autonomous", "flipped", "expected_cost"}));
    EXPECT_EQ(plus["levels"][k]["level"].number, static_cast<double>(k));
    EXPECT_EQ(plus["levels"][k]["autonomous"].items.size(), k);
  }
  EXPECT_TRUE(plus["levels"][0]["flipped"].is_null());
  // Level 1 flips a (finite) rather than c (infeasible), then c.
  EXPECT_EQ(plus["levels"][1]["flipped"].text, "a");
  EXPECT_NEAR(plus["levels"][1]["expected_cost"].number, kAAutonomous, 1e-12);
  EXPECT_EQ(plus["levels"][2]["flipped"].text, "c");
  EXPECT_TRUE(plus["levels"][2]["expected_cost"].is_null());
  EXPECT_EQ(plus["optimal_level"].number, 0.0);
  EXPECT_EQ(plus["convex"].type, Json::Type::Bool);

  const Json& exact = j["exact"];
  EXPECT_EQ(exact.keys(), (std::vector<std::string>{"autonomous", "expected_cost", "plans_evaluated", "greedy_gap"}));
  EXPECT_TRUE(exact["autonomous"].items.empty());
  EXPECT_DOUBLE_EQ(exact["expected_cost"].number, kAllManual);
  EXPECT_EQ(exact["plans_evaluated"].number, 4.0);
  EXPECT_EQ(exact["greedy_gap"].number, 0.0);
}

TEST_F(VapPlan, JsonMatchesTheLibraryOnTheBundledExamples) {
  for (const fs::path& file : testing::yaml_files(VAP_TASKS_DIR)) {
    const std::string path = file.string();
    const Json j = run_json({path, "--json"});
    const Task task = load_task_file(path);
    const Analysis a = analyze(task, AnalysisOptions{});
    EXPECT_EQ(j["task"].text, task.name) << path;
    ASSERT_EQ(j["vap_plus"]["levels"].items.size(), a.vap_plus.levels.size()) << path;
    for (std::size_t k = 0; k < a.vap_plus.levels.size(); ++k) {
      const Json& cost = j["vap_plus"]["levels"][k]["expected_cost"];
      if (std::isfinite(a.vap_plus.levels[k].expected_cost)) {
        EXPECT_EQ(cost.number, a.vap_plus.levels[k].expected_cost) << path << " level " << k;  // round trip
      } else {
        EXPECT_TRUE(cost.is_null()) << path << " level " << k;
      }
    }
    ASSERT_FALSE(j["exact"].is_null()) << path;
    EXPECT_EQ(j["exact"]["plans_evaluated"].number, std::ldexp(1.0, static_cast<int>(a.switchable.size()))) << path;
    EXPECT_EQ(j["exact"]["expected_cost"].number, a.exact->expected_cost) << path;
  }
}

TEST_F(VapPlan, ExactIsNullWhenDisabledOrAboveTheLimit) {
  EXPECT_TRUE(run_json({task_, "--json", "--no-exact"})["exact"].is_null());
  EXPECT_TRUE(run_json({task_, "--json", "--exact-limit", "0"})["exact"].is_null());
  EXPECT_TRUE(run_json({task_, "--json", "--exact-limit", "1"})["exact"].is_null());  // K = 2
  EXPECT_FALSE(run_json({task_, "--json", "--exact-limit", "2"})["exact"].is_null());
  EXPECT_FALSE(run_json({"--exact-limit", "62", "--json", task_})["exact"].is_null());  // options in any order
}

TEST_F(VapPlan, EvalJsonGivesCostsAndGroupIndices) {
  // Unnamed switchable subtasks default to manual: S takes its group 1 (n_b).
  Json j = run_json({task_, "--eval", "", "--json"});
  EXPECT_EQ(j.keys(), (std::vector<std::string>{"expected_cost", "feasible", "nodes"}));
  EXPECT_DOUBLE_EQ(j["expected_cost"].number, kAllManual);
  EXPECT_TRUE(j["feasible"].boolean);
  EXPECT_EQ(j["nodes"].keys(), (std::vector<std::string>{"S", "n_a", "n_b", "n_c", "G"}));
  for (const auto& [id, node] : j["nodes"].members) {
    EXPECT_EQ(node.keys(), (std::vector<std::string>{"expected_cost", "group"})) << id;
  }
  EXPECT_EQ(j["nodes"]["S"]["group"].number, 1.0);
  EXPECT_DOUBLE_EQ(j["nodes"]["n_a"]["expected_cost"].number, 4.7);
  EXPECT_EQ(j["nodes"]["n_a"]["group"].number, 0.0);
  EXPECT_DOUBLE_EQ(j["nodes"]["n_b"]["expected_cost"].number, 2.5);
  EXPECT_DOUBLE_EQ(j["nodes"]["n_c"]["expected_cost"].number, 3.0);
  EXPECT_EQ(j["nodes"]["G"]["expected_cost"].number, 0.0);
  EXPECT_TRUE(j["nodes"]["G"]["group"].is_null());

  // a autonomous: S's group 1 is disabled, so group 0.
  j = run_json({task_, "--eval", "a=autonomous,c=manual", "--json"});
  EXPECT_NEAR(j["expected_cost"].number, kAAutonomous, 1e-12);
  EXPECT_EQ(j["nodes"]["S"]["group"].number, 0.0);
  EXPECT_NEAR(j["nodes"]["n_a"]["expected_cost"].number, kAAutonomous, 1e-12);

  // c autonomous: infeasible, null costs and groups where the goal is out of reach.
  j = run_json({task_, "--eval", "c=A", "--json"});
  EXPECT_TRUE(j["expected_cost"].is_null());
  EXPECT_FALSE(j["feasible"].boolean);
  EXPECT_EQ(j["feasible"].type, Json::Type::Bool);
  for (const char* id : {"S", "n_a", "n_b", "n_c"}) {
    EXPECT_TRUE(j["nodes"][id]["expected_cost"].is_null()) << id;
    EXPECT_TRUE(j["nodes"][id]["group"].is_null()) << id;
  }
  EXPECT_EQ(j["nodes"]["G"]["expected_cost"].number, 0.0);
}

TEST_F(VapPlan, JsonEscapesNamesAndStaysValid) {
  std::string text = kTask;
  text.replace(text.find("name: cli-test"), 14, "name: \"quote \\\" backslash \\\\ tab \\t caf\xc3\xa9\"");
  const Json j = run_json({write("escaped.yaml", text), "--json"});
  EXPECT_EQ(j["task"].text, "quote \" backslash \\ tab \t caf\xc3\xa9");
}

// Cells of the row whose first word is `label`.
std::vector<std::string> row(const std::string& text, const std::string& label) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string first;
    words >> first;
    if (first == label) {
      std::vector<std::string> cells;
      for (std::string w; words >> w;) cells.push_back(w);
      return cells;
    }
  }
  return {};
}

std::string line_starting(const std::string& text, const std::string& start) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(start, 0) == 0) return line;
  }
  return {};
}

TEST_F(VapPlan, TextTableHasModesCostsAndTheOptimumMarked) {
  const ProcessResult r = run({task_});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string& out = r.out;
  EXPECT_EQ(row(out, "Level"), (std::vector<std::string>{"0", "1", "2"}));
  EXPECT_EQ(row(out, "a"), (std::vector<std::string>{"M", "A", "A"}));
  EXPECT_EQ(row(out, "b"), (std::vector<std::string>{"M", "M", "M", "(fixed)"}));
  EXPECT_EQ(row(out, "c"), (std::vector<std::string>{"M", "M", "A"}));
  EXPECT_EQ(row(out, "Flipped"), (std::vector<std::string>{"-", "a", "c"}));
  std::vector<std::string> costs = row(out, "Expected");
  EXPECT_EQ(costs, (std::vector<std::string>{"cost", "2.50", "3.72", "infeasible"}));
  // The one '*' sits in the level 0 column: its last character lines up with
  // the right-aligned "0" of the header.
  const std::string header = line_starting(out, "Level");
  const std::string optimum = line_starting(out, "Optimum");
  ASSERT_FALSE(optimum.empty()) << out;
  EXPECT_EQ(std::count(optimum.begin(), optimum.end(), '*'), 1) << optimum;
  EXPECT_EQ(optimum.find('*'), header.find('0')) << header << "\n" << optimum;
  EXPECT_NE(out.find("Optimal level: 0 of 2, expected cost 2.50 s, autonomous: none"), std::string::npos) << out;
  EXPECT_NE(out.find("VAP levels (ranking by autonomous success probability: c, a)"), std::string::npos) << out;
  EXPECT_NE(out.find("Exact optimum: expected cost 2.50 s, autonomous: none (4 plans evaluated)"), std::string::npos)
      << out;
  EXPECT_NE(out.find("Greedy gap: 0%"), std::string::npos) << out;
}

TEST_F(VapPlan, TextWithoutExactSaysSo) {
  const ProcessResult r = run({task_, "--no-exact"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Exact optimum: not computed"), std::string::npos) << r.out;
}

TEST_F(VapPlan, EvalText) {
  const ProcessResult r = run({task_, "--eval", "a=autonomous"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Plan: a=autonomous b=manual c=manual"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Expected cost: 3.72 s"), std::string::npos) << r.out;
}

// ---- --sessions: estimates from recorded sessions and their intervals.

// An events.jsonl of `trials` trials over kTask: a runs in `a_mode` (failing
// with a soft error in every third trial, with durations 1, 2, 3, ...), then b
// and c manually; every trial succeeds.
std::string events_text(int trials, const char* a_mode) {
  std::ostringstream out;
  double t = 0.0;
  for (int i = 1; i <= trials; ++i) {
    auto module = [&](const char* id, const char* mode, const char* outcome, double duration) {
      t += duration;
      out << R"({"event": "module_end", "t": )" << t << R"(, "trial": )" << i << R"(, "node": "n_)" << id
          << R"(", "subtask": ")" << id << R"(", "mode": ")" << mode << R"(", "outcome": ")" << outcome
          << R"(", "duration": )" << duration << "}\n";
    };
    out << R"({"event": "trial_start", "t": )" << t << R"(, "trial": )" << i
        << R"(, "level": 0, "planner": "fixed", "plan": {"a": ")" << a_mode << R"(", "b": "manual", "c": "manual"}})"
        << "\n";
    const double start = t;
    if (i % 3 == 0) module("a", a_mode, "soft_error", 1.0 + i % 4);
    module("a", a_mode, "success", 1.0 + i % 5);
    module("b", "manual", "success", 0.5 + 0.1 * (i % 3));
    module("c", "manual", "success", 3.0 + 0.2 * (i % 2));
    out << R"({"event": "trial_end", "t": )" << t << R"(, "trial": )" << i << R"(, "outcome": "success", "duration": )"
        << t - start << "}\n";
  }
  return out.str();
}

class VapPlanSessions : public VapPlan {
 protected:
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(VapPlan::SetUp());
    manual_ = write("manual.jsonl", events_text(12, "manual"));
    autonomous_ = write("autonomous.jsonl", events_text(9, "autonomous"));
  }
  // The task `vap-stats --into` writes from the same sessions.
  std::string estimated_by_vap_stats() {
    const std::string into = (dir_ / "estimated.yaml").string();
    const ProcessResult r =
        testing::run_process(VAP_STATS_EXE, {"--task", task_, "--into", into, manual_, autonomous_});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return into;
  }
  std::string manual_, autonomous_;
};

TEST_F(VapPlanSessions, LevelsAreThoseOfTheTaskVapStatsEstimatesWithAnIntervalEach) {
  const Json plain = run_json({estimated_by_vap_stats(), "--json"});
  const Json j = run_json({task_, "--json", "--sessions", manual_, autonomous_});
  const Json& levels = j["vap_plus"]["levels"];
  ASSERT_EQ(levels.items.size(), plain["vap_plus"]["levels"].items.size());
  double p_optimal = 0.0;
  for (std::size_t i = 0; i < levels.items.size(); ++i) {
    const Json& l = levels[i];
    EXPECT_EQ(l.keys(),
              (std::vector<std::string>{"level", "autonomous", "flipped", "expected_cost", "ci", "p_optimal"}));
    const Json& cost = plain["vap_plus"]["levels"][i]["expected_cost"];
    EXPECT_EQ(l["expected_cost"].is_null(), cost.is_null()) << i;
    if (!cost.is_null()) {
      EXPECT_DOUBLE_EQ(l["expected_cost"].number, cost.number) << i;
      ASSERT_EQ(l["ci"].items.size(), 2u);
      EXPECT_LT(l["ci"][0].number, l["ci"][1].number) << i;
      EXPECT_LE(l["ci"][0].number, cost.number) << i;
      EXPECT_GE(l["ci"][1].number, cost.number) << i;
    } else {
      EXPECT_TRUE(l["ci"][0].is_null()) << i;  // every draw infeasible (c autonomous)
      EXPECT_EQ(l["p_optimal"].number, 0.0) << i;
    }
    p_optimal += l["p_optimal"].number;
  }
  EXPECT_NEAR(p_optimal, 1.0, 1e-12);
  EXPECT_EQ(j["all_manual"]["expected_cost"].number, plain["all_manual"]["expected_cost"].number);
  const Json& u = j["uncertainty"];
  EXPECT_EQ(u.keys(), (std::vector<std::string>{"trials", "sessions", "samples", "seed", "level"}));
  EXPECT_EQ(u["trials"].number, 21.0);
  EXPECT_EQ(u["sessions"].number, 2.0);
  EXPECT_EQ(u["samples"].number, 2000.0);
}

TEST_F(VapPlanSessions, TheSeedDecidesTheDraws) {
  const ProcessResult a = run({task_, "--json", "--sessions", manual_, autonomous_, "--seed", "5", "--samples", "300"});
  const ProcessResult b = run({task_, "--seed", "5", "--json", "--samples", "300", "--sessions", manual_, autonomous_});
  const ProcessResult c = run({task_, "--json", "--sessions", manual_, autonomous_, "--seed", "6", "--samples", "300"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
  EXPECT_EQ(parse_json(a.out)["uncertainty"]["seed"].number, 5.0);
}

TEST_F(VapPlanSessions, EvalGivesThePlansInterval) {
  const Json plain = run_json({estimated_by_vap_stats(), "--json", "--eval", "a=A"});
  const Json j = run_json({task_, "--json", "--eval", "a=A", "--sessions", autonomous_, manual_});
  EXPECT_EQ(j.keys(),
            (std::vector<std::string>{"expected_cost", "feasible", "nodes", "ci", "infeasible_draws", "uncertainty"}));
  EXPECT_DOUBLE_EQ(j["expected_cost"].number, plain["expected_cost"].number);
  EXPECT_LE(j["ci"][0].number, j["expected_cost"].number);
  EXPECT_GE(j["ci"][1].number, j["expected_cost"].number);
  EXPECT_EQ(j["infeasible_draws"].number, 0.0);

  const ProcessResult text = run({task_, "--eval", "a=A", "--sessions", autonomous_, manual_});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("Estimated from 21 trials of 2 sessions"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("Interval of the expected cost: ["), std::string::npos) << text.out;
}

TEST_F(VapPlanSessions, TextHasTheIntervalTable) {
  const ProcessResult r = run({task_, "--sessions", manual_, autonomous_});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Estimated from 21 trials of 2 sessions (4 modules); 95% intervals from 2000 draws, seed 1"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Level  Expected cost  95% interval"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("    2     infeasible  infeasible                0.000"), std::string::npos) << r.out;
}

TEST_F(VapPlanSessions, BadSessionArgumentsExitWith2) {
  expect_usage_error({task_, "--sessions"}, "--sessions needs at least one session folder or events file");
  expect_usage_error({task_, "--sessions", "--json"}, "--sessions needs at least one session folder or events file");
  expect_usage_error({task_, "--sessions", manual_, "--sessions", manual_}, "--sessions given twice");
  for (const char* n : {"99", "x", "1000001", "-5", ""}) {
    expect_usage_error({task_, "--sessions", manual_, "--samples", n}, "--samples must be a whole number from 100");
  }
  expect_usage_error({task_, "--sessions", manual_, "--seed", "-1"}, "--seed must be a whole number from 0");
  expect_usage_error({task_, "--samples", "500"}, "--samples, --seed, --blame and --soft-errors need --sessions");
  expect_usage_error({task_, "--blame", "last"}, "--samples, --seed, --blame and --soft-errors need --sessions");
  expect_usage_error({task_, "--soft-errors", "fold"}, "--samples, --seed, --blame and --soft-errors need --sessions");
  expect_usage_error({task_, "--sessions", manual_, "--blame", "first"}, "--blame must be all or last, got 'first'");
  expect_usage_error({task_, "--sessions", manual_, "--soft-errors", "retry"},
                     "--soft-errors must be fail or fold, got 'retry'");
  const std::string missing = (dir_ / "missing").string();
  const ProcessResult r = run({task_, "--sessions", missing});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
}

TEST_F(VapPlanSessions, HelpNamesTheSessionOptions) {
  const ProcessResult r = run({"--help"});
  for (const char* option : {"--sessions DIR...", "--samples N", "--seed N", "--soft-errors HOW", "docs/uncertainty.md"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
}

}  // namespace
}  // namespace vap::planner
