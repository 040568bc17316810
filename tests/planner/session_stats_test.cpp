// vap-stats (docs/sessions.md, "Estimation"): the estimation library on
// hand-written sessions with answers worked out by hand, bad input, a seeded
// mutation test, and the real vap-stats executable (JSON schema, --into then
// vap-plan, exit codes).
//
// The fixtures (data/sessions/):
//   task.yaml: subtasks xy, select (both switchable), grasp (manual only),
//     inspect (switchable, never recorded); file order xy, select, grasp, inspect.
//   alice/ (subject alice, condition cluttered; session.json names ../task.yaml):
//     trial 1, level 0: xy M success 4 | select M soft_error 3 | select M success 2 |
//                       grasp M success 5                       -> success, 15 s
//     trial 2, level 2: xy A success 2 | select A success 1 | grasp M hard_fault 6
//                                                                -> failure, 10 s
//     trial 3, level 2: xy A hard_fault 9                        -> aborted, 9.5 s
//     trial 4, level 2: xy A success 3 | select A hard_fault 1.5 | xy A success 2.5 |
//                       select A success 1 | grasp M success 4   -> success, 13 s
//   bob/ (no session_start: subject bob, condition uncluttered from session.json):
//     trial 1, level 0: xy M success 5 | select M success 3 | grasp M hard_fault 7
//                                                                -> failure, 16 s
//     trial 2, level 2: xy A success 2 | select A success 2 | grasp M success 5
//                                                                -> success, 9 s
//     trial 3, level 0: xy M success 4, then the file ends      -> unfinished
//
// By hand, over the 5 counted trials (alice 1, 2, 4; bob 1, 2):
//   xy A:     runs 2 (A2, before A2's fault), 3 (A4, before its fault), 2.5 (A4,
//             after it), 2 (B2): n 4; blame all 2, last 0; mean 9.5/4 = 2.375,
//             squared deviations .140625 + .390625 + .015625 + .140625 = .6875,
//             sd = sqrt(.6875/3) = 0.478714
//   xy M:     4 (A1), 5 (B1, before B1's fault): n 2; all 1, last 0; mean 4.5, sd 0.707107
//   select A: 1 (A2, before fault), 1.5 (A4 hard fault), 1 (A4 after), 2 (B2):
//             n 4; all 2, last 1; mean 5.5/4 = 1.375, sd 0.478714
//   select M: 3 (A1 soft error), 2 (A1), 3 (B1, before fault): n 3; all 2, last 1;
//             mean 8/3, sd sqrt(((1/3)² + (2/3)² + (1/3)²)/2) = 0.577350
//   grasp M:  5, 6 (fault), 4, 7 (fault), 5: n 5; all 2, last 2 (faults only);
//             mean 27/5 = 5.4, sd sqrt((.16 + .36 + 1.96 + 2.56 + .16)/4) = sqrt(1.3) = 1.140175
//   inspect:  no data, absent.
//   level 0: A1 success 15, B1 failure 16: 2 trials, mean 15.5, var 0.5, rate 1/2
//   level 2: A2 failure 10, A4 success 13, B2 success 9: 3 trials, mean 32/3,
//            var ((2/3)² + (7/3)² + (5/3)²)/2 = 13/3, rate 1/3  -> favoured: 2
//   trial indices: alice trials 1, 2, 4 -> 1, 2, 3 (the aborted trial 3 has none);
//                  bob 1, 2 -> 1, 2.
#include "planner/session_stats.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "planner/atomic_file.hpp"
#include "planner/task_loader.hpp"
#include "planner/vap_stats_cli.hpp"
#include "run_process.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

namespace fs = std::filesystem;
using testing::ProcessResult;
using OrderedJson = nlohmann::ordered_json;

const fs::path kSessions = fs::path(VAP_TEST_DATA_DIR) / "sessions";
const std::string kAlice = (kSessions / "alice").string();
const std::string kBob = (kSessions / "bob").string();
const std::string kTaskFile = (kSessions / "task.yaml").string();

ProcessResult run_stats(const std::vector<std::string>& args) {
  ProcessResult r = testing::run_process(VAP_STATS_EXE, args);
  EXPECT_FALSE(r.timed_out);
  return r;
}

const ModuleEstimate* find_module(const Estimates& e, const std::string& subtask, Mode mode) {
  for (const ModuleEstimate& m : e.modules) {
    if (m.subtask == subtask && m.mode == mode) return &m;
  }
  return nullptr;
}

void expect_module(const Estimates& e, const std::string& subtask, Mode mode, int n, int failures, double cost,
                   double sd) {
  const ModuleEstimate* m = find_module(e, subtask, mode);
  ASSERT_NE(m, nullptr) << subtask << " " << to_string(mode);
  EXPECT_EQ(m->n, n) << subtask;
  EXPECT_EQ(m->failures, failures) << subtask << " " << to_string(mode);
  EXPECT_DOUBLE_EQ(m->p, 1.0 - static_cast<double>(failures) / n) << subtask;
  const Interval ci = wilson_interval(n - failures, n);
  EXPECT_DOUBLE_EQ(m->p_low, ci.low);
  EXPECT_DOUBLE_EQ(m->p_high, ci.high);
  EXPECT_NEAR(m->cost, cost, 1e-12) << subtask;
  if (std::isnan(sd)) {
    EXPECT_TRUE(std::isnan(m->cost_sd)) << subtask;
  } else {
    EXPECT_NEAR(m->cost_sd, sd, 1e-6) << subtask;
  }
}

const Estimates& group(const StatsReport& r, const std::string& key) {
  for (const auto& [k, e] : r.groups) {
    if (k == key) return e;
  }
  throw std::runtime_error("no group " + key);
}

std::vector<std::string> group_keys(const StatsReport& r) {
  std::vector<std::string> keys;
  for (const auto& g : r.groups) keys.push_back(g.first);
  return keys;
}

// ---- Wilson score interval

TEST(WilsonInterval, MatchesTheFormulaOnConcreteNumbers) {
  // 9/12: phat .75, z²/n = 3.841459/12 = .320122; centre (.75 + .160061)/1.320122
  // = .689376; half = 1.959964/1.320122 * sqrt(.015625 + .006669) = .221676.
  const Interval a = wilson_interval(9, 12);
  EXPECT_NEAR(a.low, 0.4677, 5e-5);
  EXPECT_NEAR(a.high, 0.9111, 5e-5);
  // 2/4: symmetric about .5; half = 1.959964/1.960365 * sqrt(.0625 + .060023) = .349961.
  const Interval b = wilson_interval(2, 4);
  EXPECT_NEAR(b.low, 0.150039, 1e-6);
  EXPECT_NEAR(b.high, 0.849961, 1e-6);
  EXPECT_NEAR(b.low + b.high, 1.0, 1e-15);
  // 0/5: low exactly 0, high = z²/n / (1 + z²/n) = .768292/1.768292 = .434482.
  const Interval c = wilson_interval(0, 5);
  EXPECT_EQ(c.low, 0.0);
  EXPECT_NEAR(c.high, 0.434482, 1e-6);
  // n/n: high 1 (never above), low = 1 - .434482 for n = 5.
  const Interval d = wilson_interval(5, 5);
  EXPECT_EQ(d.high, 1.0);
  EXPECT_NEAR(d.low, 1.0 - 0.434482, 1e-6);
  // Narrower with more data at the same proportion.
  const Interval e = wilson_interval(90, 120);
  EXPECT_GT(e.low, a.low);
  EXPECT_LT(e.high, a.high);
}

// ---- Estimation on the hand-written sessions

class SessionFixture : public ::testing::Test {
 protected:
  static SessionData read() { return read_sessions({kAlice, kBob}); }
};

TEST_F(SessionFixture, ReadsTrialsSubjectsAndIndices) {
  const SessionData d = read();
  ASSERT_EQ(d.trials.size(), 6u);  // bob's trial 3 is unfinished
  EXPECT_EQ(d.unfinished_trials, 1u);
  EXPECT_EQ(d.bad_lines(), 0u);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_EQ(d.warnings[0].text(), kBob +
                                      "/events.jsonl:17: warning: trial 3 (started here) has no trial_end: "
                                      "ignored as unfinished");
  const std::vector<std::string> subjects{"alice", "alice", "alice", "alice", "bob", "bob"};
  const std::vector<int> numbers{1, 2, 3, 4, 1, 2}, indices{1, 2, 0, 3, 1, 2};
  for (std::size_t i = 0; i < d.trials.size(); ++i) {
    EXPECT_EQ(d.trials[i].subject, subjects[i]) << i;
    EXPECT_EQ(d.trials[i].trial, numbers[i]) << i;
    EXPECT_EQ(d.trials[i].index, indices[i]) << i;
  }
  EXPECT_EQ(d.trials[2].outcome, TrialOutcome::Aborted);
  EXPECT_EQ(d.trials[4].condition, "uncluttered");  // from bob's session.json
  ASSERT_EQ(d.files.size(), 2u);
  ASSERT_TRUE(d.files[0].task_path.has_value());  // alice's ../task.yaml, resolved from the folder
  EXPECT_TRUE(fs::equivalent(*d.files[0].task_path, kTaskFile));
  EXPECT_FALSE(d.files[1].task_path.has_value());
}

TEST_F(SessionFixture, BlameAllKnownAnswers) {
  const StatsReport r = compute_stats(read(), {Blame::All, GroupBy::None});
  EXPECT_EQ(r.all.trials, 5);
  EXPECT_EQ(r.all.aborted, 1);
  ASSERT_EQ(r.all.modules.size(), 5u);
  expect_module(r.all, "xy", Mode::Autonomous, 4, 2, 2.375, std::sqrt(0.6875 / 3));
  expect_module(r.all, "xy", Mode::Manual, 2, 1, 4.5, std::sqrt(0.5));
  expect_module(r.all, "select", Mode::Autonomous, 4, 2, 1.375, std::sqrt(0.6875 / 3));
  expect_module(r.all, "select", Mode::Manual, 3, 2, 8.0 / 3, std::sqrt(1.0 / 3));
  expect_module(r.all, "grasp", Mode::Manual, 5, 2, 5.4, std::sqrt(1.3));
  EXPECT_EQ(find_module(r.all, "inspect", Mode::Manual), nullptr);  // n = 0: absent
  ASSERT_EQ(r.all.levels.size(), 2u);
  EXPECT_EQ(r.all.levels[0].level, 0);
  EXPECT_EQ(r.all.levels[0].trials, 2);
  EXPECT_DOUBLE_EQ(r.all.levels[0].duration_mean, 15.5);
  EXPECT_DOUBLE_EQ(r.all.levels[0].duration_var, 0.5);
  EXPECT_DOUBLE_EQ(r.all.levels[0].failure_rate, 0.5);
  EXPECT_EQ(r.all.levels[1].level, 2);
  EXPECT_EQ(r.all.levels[1].trials, 3);
  EXPECT_NEAR(r.all.levels[1].duration_mean, 32.0 / 3, 1e-12);
  EXPECT_NEAR(r.all.levels[1].duration_var, 13.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(r.all.levels[1].failure_rate, 1.0 / 3);
  EXPECT_EQ(r.all.favoured_level, 2);
  // Without a task: by id (grasp, select, xy), autonomous before manual.
  std::vector<std::string> order;
  for (const auto& m : r.all.modules) order.push_back(m.subtask + "/" + to_string(m.mode));
  EXPECT_EQ(order, (std::vector<std::string>{"grasp/manual", "select/autonomous", "select/manual", "xy/autonomous",
                                             "xy/manual"}));
}

TEST_F(SessionFixture, BlameLastDropsTheSuccessesBeforeAFault) {
  const StatsReport r = compute_stats(read(), {Blame::Last, GroupBy::None});
  expect_module(r.all, "xy", Mode::Autonomous, 4, 0, 2.375, std::sqrt(0.6875 / 3));
  expect_module(r.all, "xy", Mode::Manual, 2, 0, 4.5, std::sqrt(0.5));
  expect_module(r.all, "select", Mode::Autonomous, 4, 1, 1.375, std::sqrt(0.6875 / 3));
  expect_module(r.all, "select", Mode::Manual, 3, 1, 8.0 / 3, std::sqrt(1.0 / 3));  // the soft error only
  expect_module(r.all, "grasp", Mode::Manual, 5, 2, 5.4, std::sqrt(1.3));
  EXPECT_EQ(r.all.favoured_level, 2);  // levels do not depend on blame
}

// Soft errors folded into the retry that follows them (SoftErrors::Fold),
// against the default that counts each as a failed execution.
TEST(SoftErrorRule, FoldJoinsASoftErrorWithItsRetry) {
  constexpr Mode M = Mode::Manual;
  auto run = [](const char* subtask, ModuleOutcome outcome, double duration) {
    return ModuleRun{subtask, M, outcome, duration, ""};
  };
  constexpr ModuleOutcome S = ModuleOutcome::Success, E = ModuleOutcome::SoftError, H = ModuleOutcome::HardFault;
  std::vector<TrialRecord> trials(4);
  trials[0].runs = {run("select", E, 2.0), run("select", E, 1.0), run("select", S, 3.0), run("grasp", S, 4.0)};
  trials[1].runs = {run("select", S, 2.0), run("grasp", E, 1.0), run("grasp", H, 2.0)};
  trials[1].outcome = TrialOutcome::Failure;
  trials[2].runs = {run("select", E, 5.0)};  // no retry came: the trial ended
  trials[2].outcome = TrialOutcome::Failure;
  trials[3].runs = {run("yaw", E, 1.0), run("height", S, 2.0)};  // not retried: the next module ran
  std::vector<const TrialRecord*> all;
  for (const TrialRecord& t : trials) all.push_back(&t);

  const Estimates fail = estimate(all, Blame::Last);
  expect_module(fail, "select", M, 5, 3, 13.0 / 5, std::sqrt((0.36 + 2.56 + 0.16 + 0.36 + 5.76) / 4));
  expect_module(fail, "grasp", M, 3, 2, 7.0 / 3, std::sqrt((25.0 / 9 + 16.0 / 9 + 1.0 / 9) / 2));

  const Estimates fold = estimate(all, Blame::Last, nullptr, SoftErrors::Fold);
  // select: 2 + 1 + 3 = 6 s and a success; 2 s; the unretried 5 s soft error.
  expect_module(fold, "select", M, 3, 1, 13.0 / 3, std::sqrt((25.0 / 9 + 49.0 / 9 + 4.0 / 9) / 2));
  // grasp: 4 s; 1 + 2 = 3 s ending in the hard fault.
  expect_module(fold, "grasp", M, 2, 1, 3.5, std::sqrt(0.5));
  expect_module(fold, "yaw", M, 1, 1, 1.0, std::nan(""));
  expect_module(fold, "height", M, 1, 0, 2.0, std::nan(""));

  // Blame all on the folded runs: select's success before grasp's hard fault is blamed too.
  const Estimates fold_all = estimate(all, Blame::All, nullptr, SoftErrors::Fold);
  EXPECT_EQ(find_module(fold_all, "select", M)->failures, 2);
  EXPECT_EQ(find_module(fold_all, "grasp", M)->failures, 1);

  EXPECT_EQ(parse_soft_errors("fold"), SoftErrors::Fold);
  EXPECT_EQ(parse_soft_errors("fail"), SoftErrors::Fail);
  EXPECT_EQ(parse_soft_errors("Fold"), std::nullopt);
}

TEST_F(SessionFixture, AbortedTrialsAreIgnored) {
  // Alice's aborted trial 3 ran xy autonomously for 9 s and faulted: were it
  // counted, xy A would have n 5, and level 2 four trials.
  const StatsReport r = compute_stats(read(), {});
  EXPECT_EQ(find_module(r.all, "xy", Mode::Autonomous)->n, 4);
  EXPECT_EQ(r.all.levels[1].trials, 3);
  // Only alice's files: the aborted trial is still not counted.
  const StatsReport a = compute_stats(read_sessions({kAlice}), {});
  EXPECT_EQ(a.all.trials, 3);
  EXPECT_EQ(a.all.aborted, 1);
}

TEST_F(SessionFixture, TaskOrdersModules) {
  const Task task = load_task_file(kTaskFile);
  const StatsReport r = compute_stats(read(), {}, &task);
  std::vector<std::string> order;
  for (const auto& m : r.all.modules) order.push_back(m.subtask + "/" + to_string(m.mode));
  EXPECT_EQ(order, (std::vector<std::string>{"xy/autonomous", "xy/manual", "select/autonomous", "select/manual",
                                             "grasp/manual"}));
}

TEST_F(SessionFixture, GroupsBySubject) {
  const StatsReport r = compute_stats(read(), {Blame::All, GroupBy::Subject});
  EXPECT_EQ(group_keys(r), (std::vector<std::string>{"alice", "bob"}));
  const Estimates& alice = group(r, "alice");
  EXPECT_EQ(alice.trials, 3);
  // xy A: 2 (blamed), 3 (blamed), 2.5: n 3, failures 2, mean 2.5, sd .5.
  expect_module(alice, "xy", Mode::Autonomous, 3, 2, 2.5, 0.5);
  expect_module(alice, "xy", Mode::Manual, 1, 0, 4.0, std::nan(""));
  EXPECT_EQ(alice.favoured_level, 0);  // level 0: 0/1 failed; level 2: 1/2
  const Estimates& bob = group(r, "bob");
  EXPECT_EQ(bob.trials, 2);
  expect_module(bob, "xy", Mode::Manual, 1, 1, 5.0, std::nan(""));  // blamed for grasp's fault
  expect_module(bob, "grasp", Mode::Manual, 2, 1, 6.0, std::sqrt(2.0));
  EXPECT_EQ(bob.favoured_level, 2);
  // The top-level figures stay those of all files.
  EXPECT_EQ(r.all.trials, 5);
}

TEST_F(SessionFixture, GroupsByTrialIndex) {
  const StatsReport r = compute_stats(read(), {Blame::All, GroupBy::Trial});
  EXPECT_EQ(group_keys(r), (std::vector<std::string>{"1", "2", "3"}));
  const Estimates& first = group(r, "1");  // alice 1 and bob 1, both level 0
  EXPECT_EQ(first.trials, 2);
  ASSERT_EQ(first.levels.size(), 1u);
  EXPECT_EQ(first.levels[0].level, 0);
  expect_module(first, "xy", Mode::Manual, 2, 1, 4.5, std::sqrt(0.5));
  const Estimates& second = group(r, "2");  // alice 2 (failure 10), bob 2 (success 9)
  EXPECT_EQ(second.trials, 2);
  EXPECT_DOUBLE_EQ(second.levels[0].failure_rate, 0.5);
  const Estimates& third = group(r, "3");  // alice 4 only
  EXPECT_EQ(third.trials, 1);
  expect_module(third, "xy", Mode::Autonomous, 2, 1, 2.75, std::sqrt(0.125));
  EXPECT_TRUE(std::isnan(third.levels[0].duration_var));  // one trial: no sample variance
}

TEST_F(SessionFixture, GroupsByCondition) {
  const StatsReport r = compute_stats(read(), {Blame::All, GroupBy::Condition});
  EXPECT_EQ(group_keys(r), (std::vector<std::string>{"cluttered", "uncluttered"}));
  EXPECT_EQ(group(r, "cluttered").trials, 3);
  EXPECT_EQ(group(r, "uncluttered").trials, 2);
}

TEST(TrialIndex, CountsEachSubjectAcrossFilesInOrder) {
  // Alice twice: her second session's trials continue her count (1..3, then 4..6).
  const SessionData d = read_sessions({kAlice, kBob, kAlice});
  std::vector<int> alice;
  for (const TrialRecord& t : d.trials) {
    if (t.subject == "alice" && t.outcome != TrialOutcome::Aborted) alice.push_back(t.index);
  }
  EXPECT_EQ(alice, (std::vector<int>{1, 2, 3, 4, 5, 6}));
}

// ---- The favoured level and each of its ties

LevelSummary level(int l, int successes, int failures, double mean) {
  LevelSummary s;
  s.level = l;
  s.successes = successes;
  s.failures = failures;
  s.trials = successes + failures;
  s.duration_mean = mean;
  s.failure_rate = static_cast<double>(failures) / s.trials;
  return s;
}

TEST(FavouredLevel, LeastFailureRateFirst) {
  // Level 1 is slower but fails less.
  EXPECT_EQ(favoured_level({level(0, 5, 5, 10.0), level(1, 9, 1, 90.0), level(2, 8, 2, 20.0)}), 1);
}

TEST(FavouredLevel, EqualRatesThenLeastMeanDuration) {
  EXPECT_EQ(favoured_level({level(0, 3, 1, 50.0), level(1, 3, 1, 40.0), level(2, 3, 1, 45.0)}), 1);
  // 1/3 and 2/6 are the same rate: compared as fractions.
  EXPECT_EQ(favoured_level({level(3, 2, 1, 30.0), level(4, 4, 2, 29.0)}), 4);
}

TEST(FavouredLevel, EqualRatesAndMeansThenTheHigherLevel) {
  EXPECT_EQ(favoured_level({level(0, 4, 0, 56.0), level(3, 2, 0, 56.0), level(2, 1, 0, 56.0)}), 3);
  // Means equal up to rounding (0.1 + 0.2 vs 0.3) are a tie.
  EXPECT_EQ(favoured_level({level(1, 1, 0, 0.1 + 0.2), level(2, 1, 0, 0.3)}), 2);
  // A tie on both with the lower level listed last still picks the higher one.
  EXPECT_EQ(favoured_level({level(5, 1, 1, 7.0), level(2, 1, 1, 7.0)}), 5);
}

TEST(FavouredLevel, NoneWithoutLevels) { EXPECT_EQ(favoured_level({}), std::nullopt); }

// ---- Bad input

SessionData read_text(const std::string& text, const std::string& file = "f.jsonl") {
  SessionData d;
  std::istringstream in(text);
  read_events(in, file, SessionInfo{}, d);
  number_trials(d.trials);
  return d;
}

// One valid trial (level 1, xy manual success 2 s, trial 6.5 s), as in messy/.
const std::string kValidTrial =
    R"({"event": "trial_start", "t": 2, "trial": 1, "level": 1, "planner": "vap+", "plan": {"xy": "manual"}})"
    "\n"
    R"({"event": "module_end", "t": 3, "trial": 1, "node": "n_xy", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})"
    "\n"
    R"({"event": "trial_end", "t": 7, "trial": 1, "outcome": "success", "duration": 6.5})"
    "\n";

void expect_one_valid_trial(const SessionData& d) {
  const StatsReport r = compute_stats(d, {});
  EXPECT_EQ(r.all.trials, 1);
  ASSERT_EQ(r.all.modules.size(), 1u);
  expect_module(r.all, "xy", Mode::Manual, 1, 0, 2.0, std::nan(""));
  ASSERT_EQ(r.all.levels.size(), 1u);
  EXPECT_DOUBLE_EQ(r.all.levels[0].duration_mean, 6.5);
}

TEST(SessionBadInput, MessyFileReportsEveryBadLineWithFileAndLine) {
  const std::string file = (kSessions / "messy" / "events.jsonl").string();
  const SessionData d = read_sessions({file});
  using K = SessionWarning::Kind;
  const std::vector<std::pair<std::size_t, K>> expected{
      {2, K::Inconsistent},  // module_end before any trial_start
      {4, K::Inconsistent},  // the trial_start line repeated
      {5, K::Malformed},     // "duration": "2"
      {7, K::Unknown},       // unknown event "teleport": a warning, not a bad line
      {8, K::Malformed},     // no duration
      {9, K::Inconsistent},  // module_end of trial 2 inside trial 1
      {10, K::Malformed},    // binary junk, invalid UTF-8
      {11, K::Malformed},    // truncated
      {12, K::Malformed},    // empty
      {13, K::Malformed},    // an array
      {15, K::Inconsistent}  // trial 1 again after it ended: lines 15-17 ignored
  };
  ASSERT_EQ(d.warnings.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(d.warnings[i].line, expected[i].first);
    EXPECT_EQ(d.warnings[i].kind, expected[i].second) << d.warnings[i].text();
    EXPECT_EQ(d.warnings[i].text().rfind(file + ":" + std::to_string(expected[i].first) + ": warning: ", 0), 0u);
  }
  EXPECT_NE(d.warnings[2].message.find("'duration' must be a number, found a string"), std::string::npos);
  EXPECT_NE(d.warnings[3].message.find("unknown event \"teleport\""), std::string::npos);
  EXPECT_NE(d.warnings[4].message.find("without 'duration'"), std::string::npos);
  EXPECT_NE(d.warnings[6].message.find("invalid UTF-8"), std::string::npos);
  EXPECT_NE(d.warnings[7].message.find("truncated"), std::string::npos);
  EXPECT_EQ(d.malformed_lines, 6u);
  EXPECT_EQ(d.inconsistent_lines, 4u);
  EXPECT_EQ(d.unknown, 1u);
  EXPECT_EQ(d.trials.front().subject, "carol");  // from its session_start
  expect_one_valid_trial(d);
}

TEST(SessionBadInput, HugeLineIsSkippedWithoutHoldingIt) {
  // A 5 MiB line between two halves of a valid file.
  const std::string huge = "{\"event\": \"note\", \"t\": 1, \"text\": \"" + std::string(5u << 20, 'x') + "\"}\n";
  const std::string text =
      kValidTrial.substr(0, kValidTrial.find('\n') + 1) + huge + kValidTrial.substr(kValidTrial.find('\n') + 1);
  const SessionData d = read_text(text);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_EQ(d.warnings[0].line, 2u);
  EXPECT_NE(d.warnings[0].message.find("over the limit"), std::string::npos);
  expect_one_valid_trial(d);
}

TEST(SessionBadInput, BinaryJunkAndDeepNesting) {
  std::string junk;
  std::mt19937 rng(7);
  for (int i = 0; i < 20000; ++i) junk += static_cast<char>(rng() % 256);
  junk.erase(std::remove(junk.begin(), junk.end(), '\n'), junk.end());
  const SessionData d = read_text(junk + "\n" + std::string(100000, '[') + "\n" + kValidTrial);
  EXPECT_EQ(d.malformed_lines, 2u);
  EXPECT_NE(d.warnings[1].message.find("nested deeper"), std::string::npos);
  expect_one_valid_trial(d);
}

TEST(SessionBadInput, WrongTypesAndRanges) {
  const std::vector<std::string> bad{
      R"({"event": "module_end", "t": 3, "trial": 1.5, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 1, "node": "n", "subtask": "xy", "mode": "auto", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 1, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "ok", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 1, "node": "n", "subtask": "x y", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": -3, "trial": 1, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 0, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 99999999999999999999, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 1, "node": 5, "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2})",
      R"({"event": "module_end", "t": 3, "trial": 1, "node": "n", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 1e999})",
      R"({"event": "estop", "t": 3, "engaged": "yes"})",
      R"({"event": 7, "t": 3})",
      R"({"t": 3})",
      R"("just a string")",
      R"({"event": "trial_start", "t": 2, "trial": 2, "level": 1, "planner": "VAP", "plan": {}})",
      R"({"event": "trial_start", "t": 2, "trial": 2, "level": 1, "planner": "vap", "plan": {"xy": "both"}})",
  };
  std::string text = kValidTrial.substr(0, kValidTrial.find('\n') + 1);
  for (const std::string& b : bad) text += b + "\n";
  text += kValidTrial.substr(kValidTrial.find('\n') + 1);
  const SessionData d = read_text(text);
  EXPECT_EQ(d.malformed_lines, bad.size());
  EXPECT_EQ(d.inconsistent_lines, 0u);
  for (std::size_t i = 0; i < d.warnings.size(); ++i) EXPECT_EQ(d.warnings[i].line, i + 2) << d.warnings[i].text();
  expect_one_valid_trial(d);
}

// The e-stop events, plan_changed, and what a newer station may add.
TEST(SessionEvents, EstopEventsAndUnknownKeysAreReadNotBad) {
  const std::string trial_start = kValidTrial.substr(0, kValidTrial.find('\n') + 1);
  const std::string rest = kValidTrial.substr(kValidTrial.find('\n') + 1);
  const std::string text =
      trial_start +
      R"({"event": "estop", "t": 2.5, "engaged": true, "source": "joystick"})"
      "\n"
      R"({"event": "estop", "t": 2.6, "engaged": false, "source": "key"})"
      "\n"
      R"({"event": "estop_resolved", "t": 2.7, "trial": 1, "choice": "resume"})"
      "\n"
      R"({"event": "estop", "t": 2.8, "engaged": true})"
      "\n"
      R"({"event": "plan_changed", "t": 2.9, "from_level": 1, "to_level": 2, "planner": "vap+", "plan": {"xy": "autonomous"}, "reason": "estimates", "expected_gain": -0.5, "p_better": 0.8})"
      "\n"
      R"({"event": "note", "t": 2.95, "text": "hello", "author": "exp"})"
      "\n"
      R"({"event": "camera_lost", "t": 2.96})"
      "\n" +
      rest;
  const SessionData d = read_text(text);
  EXPECT_EQ(d.bad_lines(), 0u);
  ASSERT_EQ(d.warnings.size(), 2u);
  EXPECT_EQ(d.warnings[0].kind, SessionWarning::Kind::Unknown);
  EXPECT_EQ(d.warnings[0].line, 7u);
  EXPECT_NE(d.warnings[0].message.find("note has keys this reader does not know: \"author\""), std::string::npos)
      << d.warnings[0].message;
  EXPECT_EQ(d.warnings[1].line, 8u);
  EXPECT_NE(d.warnings[1].message.find("unknown event \"camera_lost\": ignored"), std::string::npos);
  EXPECT_EQ(d.unknown, 2u);
  expect_one_valid_trial(d);
}

TEST(SessionEvents, BadEstopFieldsAreMalformedAndAnUnknownKeyKeepsTheEvent) {
  const std::string trial_start = kValidTrial.substr(0, kValidTrial.find('\n') + 1);
  const std::string text =
      trial_start +
      R"({"event": "estop", "t": 2.5, "engaged": true, "source": "foot"})"
      "\n"
      R"({"event": "estop_resolved", "t": 2.7, "trial": 1, "choice": "retry"})"
      "\n"
      R"({"event": "estop_resolved", "t": 2.7, "trial": 1})"
      "\n"
      R"({"event": "estop_resolved", "t": 2.7, "trial": 2, "choice": "abort"})"
      "\n"
      R"({"event": "module_end", "t": 3, "trial": 1, "node": "n_xy", "subtask": "xy", "mode": "manual", "outcome": "success", "duration": 2, "paused": 4})"
      "\n"
      R"({"event": "trial_end", "t": 7, "trial": 1, "outcome": "success", "duration": 6.5})"
      "\n";
  const SessionData d = read_text(text);
  EXPECT_EQ(d.malformed_lines, 3u);
  EXPECT_EQ(d.inconsistent_lines, 1u);  // trial 2's estop_resolved inside trial 1
  EXPECT_EQ(d.unknown, 1u);
  ASSERT_EQ(d.warnings.size(), 5u);
  EXPECT_NE(d.warnings[0].message.find("'source' must be one of \"key\", \"joystick\", \"topic\", \"signal\", "
                                       "\"api\", found \"foot\""),
            std::string::npos)
      << d.warnings[0].message;
  EXPECT_NE(d.warnings[1].message.find("'choice' must be one of \"resume\", \"fail\", \"abort\""), std::string::npos);
  EXPECT_NE(d.warnings[2].message.find("without 'choice'"), std::string::npos);
  EXPECT_NE(d.warnings[4].message.find("\"paused\""), std::string::npos);
  expect_one_valid_trial(d);  // the module_end with the extra key still counts
}

TEST(SessionBadInput, SessionCutMidLine) {
  // The crash cut the last trial_end: the trial is unfinished, the cut line malformed.
  const std::string cut = kValidTrial.substr(0, kValidTrial.size() - 20);
  const SessionData d = read_text(cut);
  EXPECT_EQ(d.trials.size(), 0u);
  EXPECT_EQ(d.unfinished_trials, 1u);
  EXPECT_EQ(d.malformed_lines, 1u);
  EXPECT_EQ(compute_stats(d, {}).all.trials, 0);
  EXPECT_EQ(compute_stats(d, {}).all.favoured_level, std::nullopt);
}

TEST(SessionBadInput, WarningsStoredAreBounded) {
  std::string text;
  for (int i = 0; i < 5000; ++i) text += "junk\n";
  const SessionData d = read_text(text);
  EXPECT_EQ(d.warning_count, 5000u);
  EXPECT_EQ(d.warnings.size(), ReadOptions{}.max_warnings);
}

// ---- Seeded mutation test: never crashes or hangs, always consistent.

void expect_consistent(const SessionData& d, const std::string& what) {
  const StatsReport all = compute_stats(d, {Blame::All, GroupBy::Trial});
  const StatsReport last = compute_stats(d, {Blame::Last, GroupBy::Subject});
  std::size_t runs = 0;
  int counted = 0;
  for (const TrialRecord& t : d.trials) {
    if (t.outcome != TrialOutcome::Aborted) {
      runs += t.runs.size();
      ++counted;
    }
  }
  ASSERT_EQ(all.all.trials, counted) << what;
  ASSERT_EQ(all.all.trials + all.all.aborted, static_cast<int>(d.trials.size())) << what;
  std::size_t n_total = 0;
  ASSERT_EQ(all.all.modules.size(), last.all.modules.size()) << what;
  for (std::size_t i = 0; i < all.all.modules.size(); ++i) {
    const ModuleEstimate& a = all.all.modules[i];
    const ModuleEstimate& l = last.all.modules[i];
    n_total += static_cast<std::size_t>(a.n);
    ASSERT_GE(a.n, 1) << what;
    ASSERT_EQ(a.n, l.n) << what;
    ASSERT_LE(l.failures, a.failures) << what;  // blame last never blames more
    ASSERT_TRUE(a.failures >= 0 && a.failures <= a.n) << what;
    ASSERT_TRUE(a.p_low <= a.p + 1e-12 && a.p <= a.p_high + 1e-12 && a.p_low >= 0 && a.p_high <= 1) << what;
    ASSERT_TRUE(std::isfinite(a.cost) && a.cost >= 0) << what;
  }
  ASSERT_EQ(n_total, runs) << what;
  int level_trials = 0;
  for (const LevelSummary& l : all.all.levels) level_trials += l.trials;
  ASSERT_EQ(level_trials, counted) << what;
  ASSERT_EQ(all.all.favoured_level.has_value(), counted > 0) << what;
  int grouped = 0;
  for (const auto& g : all.groups) grouped += g.second.trials;
  ASSERT_EQ(grouped, counted) << what;
  ASSERT_LE(d.bad_lines() + d.unfinished_trials, d.warning_count) << what;
}

TEST(SessionMutation, RandomDamageNeverCrashesAndStaysConsistent) {
  const std::string base = testing::read_file(fs::path(kAlice) / "events.jsonl");
  ASSERT_FALSE(base.empty());
  std::mt19937_64 rng(20240502);
  auto below = [&](std::size_t n) { return n ? static_cast<std::size_t>(rng() % n) : 0; };
  for (int c = 0; c < 3000; ++c) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(below(4));
    std::string log;
    for (int e = 0; e < edits; ++e) {
      switch (below(6)) {
        case 0:  // truncate
          text.resize(below(text.size() + 1));
          log += "truncate ";
          break;
        case 1:  // flip bytes
          for (int k = 0, m = 1 + static_cast<int>(below(8)); k < m && !text.empty(); ++k) {
            text[below(text.size())] ^= static_cast<char>(1 + below(255));
          }
          log += "flip ";
          break;
        case 2: {  // insert junk
          std::string junk;
          for (std::size_t k = 0, m = below(64); k < m; ++k) junk += static_cast<char>(below(256));
          text.insert(below(text.size() + 1), junk);
          log += "junk ";
          break;
        }
        case 3:
        case 4: {  // duplicate or delete a line
          std::vector<std::string> lines;
          std::istringstream in(text);
          for (std::string l; std::getline(in, l);) lines.push_back(l);
          if (lines.empty()) break;
          const std::size_t i = below(lines.size());
          if (below(2)) {
            lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(below(lines.size() + 1)), lines[i]);
            log += "duplicate ";
          } else {
            lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(i));
            log += "delete ";
          }
          text.clear();
          for (const auto& l : lines) text += l + "\n";
          break;
        }
        default: {  // swap two lines
          std::vector<std::string> lines;
          std::istringstream in(text);
          for (std::string l; std::getline(in, l);) lines.push_back(l);
          if (lines.size() < 2) break;
          std::swap(lines[below(lines.size())], lines[below(lines.size())]);
          text.clear();
          for (const auto& l : lines) text += l + "\n";
          log += "swap ";
        }
      }
    }
    const std::string what = "case " + std::to_string(c) + ": " + log;
    const SessionData d = read_text(text);
    ASSERT_NO_FATAL_FAILURE(expect_consistent(d, what));
    // Deterministic: the same bytes give the same answer.
    const SessionData again = read_text(text);
    ASSERT_EQ(again.trials.size(), d.trials.size()) << what;
    ASSERT_EQ(again.warning_count, d.warning_count) << what;
  }
}

// ---- write_estimates_into

TEST(StatsInto, RefusesValuesSharedThroughAnAlias) {
  const std::string text =
      testing::task_yaml("  - {id: a, autonomous: &m {p: 0.5, cost: 1}, manual: *m}\n",
                         "    - {id: S, next: [{to: A}]}\n    - {id: A, subtask: a, next: [{to: G}]}\n    - {id: G}\n");
  const Task task = parse_task(text, "alias.yaml");
  ModuleEstimate e;
  e.subtask = "a";
  e.mode = Mode::Manual;
  e.n = 2;
  e.p = 0.5;
  e.cost = 3;
  try {
    write_estimates_into(text, task, {e});
    FAIL() << "no error";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find("YAML alias"), std::string::npos) << err.what();
  }
}

TEST(StatsInto, ReplacesOnlyTheNumbers) {
  const std::string text = testing::task_yaml(
      "  - id: a   # first\n    autonomous: {p: '0.5', cost: 1}\n    manual:\n      p: 0.25 # quarter\n      cost: 2\n",
      "    - {id: S, next: [{to: A}]}\n    - {id: A, subtask: a, next: [{to: G}]}\n    - {id: G}\n");
  const Task task = parse_task(text, "t.yaml");
  ModuleEstimate e;
  e.subtask = "a";
  e.mode = Mode::Manual;
  e.n = 4;
  e.p = 0.75;
  e.cost = 1.0 / 3;
  const IntoResult r = write_estimates_into(text, task, {e}, "note");
  std::string expected = "# note\n" + text;
  expected.replace(expected.find("0.25"), 4, "0.75");
  expected.replace(expected.find("cost: 2"), 7, "cost: 0.3333333333333333");
  EXPECT_EQ(r.text, expected);
  EXPECT_EQ(r.kept, (std::vector<std::pair<std::string, Mode>>{{"a", Mode::Autonomous}}));
}

// ---- Replacing a file atomically (vap-stats --into, the station's Save task, session.json)

class AtomicFile : public testing::TempDirTest {
 protected:
  AtomicFile() : TempDirTest("atomic-file") {}
};

TEST_F(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  const std::string path = (dir_ / "f.txt").string();
  EXPECT_EQ(write_file_atomic(path, "one\n"), "");
  EXPECT_EQ(testing::read_file(path), "one\n");
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  struct stat before {};
  ASSERT_EQ(::stat(path.c_str(), &before), 0);
  EXPECT_EQ(write_file_atomic(path, "two"), "");
  struct stat after {};
  ASSERT_EQ(::stat(path.c_str(), &after), 0);
  EXPECT_EQ(testing::read_file(path), "two");
  EXPECT_NE(before.st_ino, after.st_ino);
  EXPECT_EQ(after.st_mode & 07777, 0640u);
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir_)) names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"f.txt"});
}

TEST_F(AtomicFile, AFailureNamesTheFileAndLeavesItUntouched) {
  const std::string missing = (dir_ / "no" / "f.txt").string();
  const std::string why = write_file_atomic(missing, "x");
  EXPECT_EQ(why.rfind(missing + ": create ", 0), 0u) << why;
  EXPECT_NE(why.find("No such file or directory"), std::string::npos) << why;
  // A folder in the way of the rename: the old entry stays, the temporary goes.
  const std::string folder = (dir_ / "d").string();
  fs::create_directory(folder);
  const std::string why2 = write_file_atomic(folder, "x");
  EXPECT_EQ(why2.rfind(folder + ": rename: ", 0), 0u) << why2;
  EXPECT_TRUE(fs::is_directory(folder));
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir_)) names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"d"});
}

// ---- The vap-stats executable

TEST(VapStats, HelpMentionsEveryOption) {
  for (const char* flag : {"--help", "-h"}) {
    const ProcessResult r = run_stats({flag});
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_TRUE(r.err.empty());
    for (const char* option : {"--by", "subject", "trial", "condition", "--blame", "all", "last", "--soft-errors",
                               "fold", "--json", "--strict",
                               "--task", "--into", "--in-place", "--per-node", "--help", "-h", "FILES",
                               "Exit codes: 0"}) {
      EXPECT_NE(r.out.find(option), std::string::npos) << option;
    }
  }
}

TEST(VapStats, BadArgumentsExitWith2) {
  auto expect_error = [](const std::vector<std::string>& args, const std::string& message) {
    const ProcessResult r = run_stats(args);
    EXPECT_EQ(r.exit_code, 2) << message;
    EXPECT_TRUE(r.out.empty());
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  };
  expect_error({}, "no session folders or events files given");
  expect_error({kAlice, "--frobnicate"}, "unknown option '--frobnicate'");
  expect_error({kAlice, "--by", "colour"}, "--by must be subject, trial or condition");
  expect_error({kAlice, "--blame", "some"}, "--blame must be all or last");
  expect_error({kAlice, "--soft-errors", "retry"}, "--soft-errors must be fail or fold, got 'retry'");
  expect_error({kAlice, "--soft-errors", "fold", "--soft-errors", "fail"}, "--soft-errors given twice");
  expect_error({kAlice, "--by"}, "--by needs a value");
  expect_error({kAlice, "--by", "trial", "--by", "subject"}, "--by given twice");
  expect_error({(kSessions / "nope").string()}, "cannot open the file");
  expect_error({kBob, "--into", "/tmp/never-written.yaml"}, "--into needs a task file");
  expect_error({kAlice, "--in-place"}, "--in-place needs --task TASK.yaml");
  expect_error({kAlice, "--task", kTaskFile, "--per-node"}, "--per-node needs --into OUT.yaml (or --in-place)");
  expect_error({kAlice, "--per-node=yes", "--into", "/tmp/never-written.yaml"}, "--per-node takes no value");
  expect_error({kAlice, "--in-place", "--task", kTaskFile, "--into", "/tmp/never-written.yaml"},
               "give --into or --in-place, not both");
  expect_error({kAlice, "--task", (kSessions / "nope.yaml").string()}, "nope.yaml:1:1: error: cannot open the file");
}

TEST(VapStats, StrictExitsWith2OnBadLines) {
  const std::string messy = (kSessions / "messy" / "events.jsonl").string();
  const ProcessResult loose = run_stats({messy});
  EXPECT_EQ(loose.exit_code, 0);
  EXPECT_NE(loose.err.find(messy + ":10: warning: invalid UTF-8"), std::string::npos) << loose.err;
  const ProcessResult strict = run_stats({messy, "--strict"});
  EXPECT_EQ(strict.exit_code, 2);
  EXPECT_TRUE(strict.out.empty());
  EXPECT_NE(strict.err.find("--strict: 10 malformed or inconsistent lines"), std::string::npos) << strict.err;
  // An unfinished trial is not a bad line.
  EXPECT_EQ(run_stats({kAlice, kBob, "--strict"}).exit_code, 0);
}

OrderedJson run_json(const std::vector<std::string>& args) {
  const ProcessResult r = run_stats(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  try {
    return OrderedJson::parse(r.out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what() << "\n" << r.out;
    return {};
  }
}

std::vector<std::string> keys(const OrderedJson& j) {
  std::vector<std::string> out;
  for (const auto& item : j.items()) out.push_back(item.key());
  return out;
}

TEST(VapStats, JsonHasExactlyTheSchemaKeysInOrder) {
  const OrderedJson j = run_json({kAlice, kBob, "--json"});
  EXPECT_EQ(keys(j), (std::vector<std::string>{"format", "trials", "aborted", "blame", "soft_errors", "modules",
                                               "levels", "favoured_level", "groups"}));
  EXPECT_EQ(j["soft_errors"], "fail");
  EXPECT_EQ(j["format"], "vap-stats/1");
  EXPECT_EQ(j["trials"], 5);
  EXPECT_EQ(j["aborted"], 1);
  EXPECT_EQ(j["blame"], "all");
  EXPECT_TRUE(j["groups"].is_null());
  EXPECT_EQ(j["favoured_level"], 2);
  // The task is known from alice's session.json: its subtask order.
  std::vector<std::string> order;
  for (const auto& m : j["modules"]) {
    EXPECT_EQ(keys(m), (std::vector<std::string>{"subtask", "mode", "n", "failures", "p", "p_low", "p_high", "cost",
                                                 "cost_sd"}));
    order.push_back(m["subtask"].get<std::string>() + "/" + m["mode"].get<std::string>());
  }
  EXPECT_EQ(order, (std::vector<std::string>{"xy/autonomous", "xy/manual", "select/autonomous", "select/manual",
                                             "grasp/manual"}));
  EXPECT_EQ(j["modules"][0]["n"], 4);
  EXPECT_EQ(j["modules"][0]["failures"], 2);
  EXPECT_EQ(j["modules"][0]["p"].get<double>(), 0.5);
  EXPECT_EQ(j["modules"][0]["cost"].get<double>(), 2.375);
  ASSERT_EQ(j["levels"].size(), 2u);
  for (const auto& l : j["levels"]) {
    EXPECT_EQ(keys(l), (std::vector<std::string>{"level", "trials", "duration_mean", "duration_var", "failure_rate"}));
  }
  EXPECT_EQ(j["levels"][0]["level"], 0);
  EXPECT_EQ(j["levels"][1]["level"], 2);
  EXPECT_EQ(j["levels"][0]["duration_var"].get<double>(), 0.5);

  // Events files alone (no session.json, no task): modules by id.
  const OrderedJson bare = run_json({(fs::path(kAlice) / "events.jsonl").string(),
                                     (fs::path(kBob) / "events.jsonl").string(), "--json", "--blame", "last"});
  EXPECT_EQ(bare["blame"], "last");
  EXPECT_EQ(run_json({kAlice, "--json", "--soft-errors", "fold"})["soft_errors"], "fold");
  EXPECT_EQ(bare["modules"][0]["subtask"], "grasp");
  EXPECT_EQ(bare["modules"][1]["subtask"], "select");
  EXPECT_EQ(bare["modules"][1]["mode"], "autonomous");
  EXPECT_EQ(bare["modules"][1]["failures"], 1);
}

TEST(VapStats, JsonGroups) {
  const OrderedJson j = run_json({kAlice, kBob, "--json", "--by", "trial"});
  ASSERT_TRUE(j["groups"].is_object());
  EXPECT_EQ(keys(j["groups"]), (std::vector<std::string>{"1", "2", "3"}));
  for (const auto& g : j["groups"].items()) {
    EXPECT_EQ(keys(g.value()), (std::vector<std::string>{"trials", "modules", "levels", "favoured_level"}));
  }
  EXPECT_EQ(j["groups"]["3"]["trials"], 1);
  EXPECT_TRUE(j["groups"]["3"]["levels"][0]["duration_var"].is_null());  // one trial
  EXPECT_EQ(j["trials"], 5);                                             // the top level stays all files together
  const OrderedJson s = run_json({kAlice, kBob, "--json", "--by=subject"});
  EXPECT_EQ(keys(s["groups"]), (std::vector<std::string>{"alice", "bob"}));
  EXPECT_EQ(s["groups"]["alice"]["favoured_level"], 0);
}

TEST(VapStats, TextTablesMarkTheFavouredLevel) {
  const ProcessResult r = run_stats({kAlice, kBob});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("5 trials counted (1 aborted and 1 unfinished ignored) from 2 files; blame rule: all"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("xy       autonomous  4         2  0.500  [0.150, 0.850]  2.375  0.479"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("2       3          2         1         0.333          10.67      4.33  <- favoured"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.err.find("warning: trial 3 (started here) has no trial_end"), std::string::npos);
}

class VapStatsInto : public testing::TempDirTest {
 protected:
  VapStatsInto() : TempDirTest("vap-stats-into") {}
};

TEST_F(VapStatsInto, VapPlanAcceptsTheResultAndItHoldsTheEstimates) {
  const std::string out = (dir_ / "estimated.yaml").string();
  const ProcessResult r = run_stats({kAlice, kBob, "--into", out, "--task", kTaskFile});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // inspect has no data: kept and listed.
  EXPECT_NE(r.err.find("no data for 'inspect' autonomous: " + out + " keeps p 0.9, cost 1.5"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("no data for 'inspect' manual"), std::string::npos);

  const ProcessResult plan = testing::run_process(VAP_PLAN_EXE, {out, "--json"});
  EXPECT_EQ(plan.exit_code, 0) << plan.err;

  const Task task = load_task_file(out);
  const StatsReport expected = compute_stats(read_sessions({kAlice, kBob}), {});
  for (const ModuleEstimate& e : expected.all.modules) {
    const Module& m = *task.subtasks[task.subtask_index(e.subtask)].module(e.mode);
    EXPECT_EQ(m.p, e.p) << e.subtask;
    EXPECT_EQ(m.cost, e.cost) << e.subtask;
  }
  const Module& inspect = *task.subtasks[task.subtask_index("inspect")].module(Mode::Autonomous);
  EXPECT_EQ(inspect.p, 0.9);
  EXPECT_EQ(inspect.cost, 1.5);
  // Comments and layout kept: every original line that holds no replaced number is there unchanged.
  const std::string text = testing::read_file(out);
  EXPECT_EQ(text.rfind("# vap-stats --into: p and cost estimated from 5 trials (blame all)", 0), 0u);
  for (const char* line :
       {"# A small bin-picking task for the vap-stats tests", "  - id: xy                      # block-style modules\n",
        "      p: 0.5      # from the thesis\n", "      cost: 2.375\n",
        "    autonomous: {p: 0.5, cost: 1.375}     # flow style\n",
        "    manual: {p: 0.6, cost: 5.4}       # fixed: manual only\n", "    autonomous: {p: 0.9, cost: 1.5}\n",
        "      on_failure: {cost: 3, goto: S}\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  // The same number of lines as the task plus the header comment.
  const std::string original = testing::read_file(kTaskFile);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), std::count(original.begin(), original.end(), '\n') + 1);
}

struct FileId {
  ino_t inode = 0;
  std::string bytes;
  bool operator==(const FileId& o) const { return inode == o.inode && bytes == o.bytes; }
};

FileId file_id(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return {st.st_ino, testing::read_file(path)};
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST_F(VapStatsInto, TheTaskFileItselfIsNeverTheOutputWithoutInPlace) {
  const std::string task = write("task.yaml", testing::read_file(kTaskFile));
  const FileId before = file_id(task);
  for (const std::string& into : {task, (dir_ / "." / "task.yaml").string()}) {
    const ProcessResult r = run_stats({kAlice, kBob, "--task", task, "--into", into});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--into " + into + " is the task file " + task +
                         " itself: give another output file, or --in-place to replace the task file"),
              std::string::npos)
        << r.err;
  }
  EXPECT_TRUE(file_id(task) == before);
  // Another output: the task stays as it was, and no temporary file is left.
  const std::string out = (dir_ / "out.yaml").string();
  ASSERT_EQ(run_stats({kAlice, kBob, "--task", task, "--into", out}).exit_code, 0);
  EXPECT_TRUE(file_id(task) == before);
  EXPECT_EQ(names_in(dir_), (std::vector<std::string>{"out.yaml", "task.yaml"}));
  EXPECT_EQ(load_task_file(out).subtasks[0].module(Mode::Autonomous)->p, 0.5);  // xy A: 2 failures of 4
}

TEST_F(VapStatsInto, InPlaceReplacesTheTaskAtomically) {
  const std::string task = write("task.yaml", testing::read_file(kTaskFile));
  ASSERT_EQ(::chmod(task.c_str(), 0600), 0);
  const std::string link = (dir_ / "link.yaml").string();
  fs::create_symlink("task.yaml", link);
  const FileId before = file_id(task);
  const ProcessResult r = run_stats({kAlice, kBob, "--task", link, "--in-place"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Wrote " + fs::canonical(task).string() + ": 5 modules estimated, 2 kept"), std::string::npos)
      << r.out;
  const FileId after = file_id(task);
  EXPECT_NE(after.inode, before.inode) << "rewritten in place, not renamed over";
  EXPECT_TRUE(fs::is_symlink(link)) << "the link is kept, its target replaced";
  EXPECT_EQ(names_in(dir_), (std::vector<std::string>{"link.yaml", "task.yaml"}));
  EXPECT_EQ(fs::status(task).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(after.bytes.rfind("# vap-stats --in-place: p and cost estimated from 5 trials", 0), 0u);
  const Task estimated = load_task_file(task);
  EXPECT_EQ(estimated.subtasks[estimated.subtask_index("select")].module(Mode::Autonomous)->p, 0.5);
  EXPECT_EQ(testing::run_process(VAP_PLAN_EXE, {task}).exit_code, 0);
}

TEST_F(VapStatsInto, AnUnwritableOutputExitsWith1AndSaysWhy) {
  const std::string out = (dir_ / "missing" / "out.yaml").string();
  const ProcessResult r = run_stats({kAlice, kBob, "--task", kTaskFile, "--into", out});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cannot write " + out + ": create "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("No such file or directory"), std::string::npos) << r.err;
}

TEST_F(VapStatsInto, TaskFromSessionJsonAndBlameLast) {
  const std::string out = (dir_ / "last.yaml").string();
  const ProcessResult r = run_stats({kAlice, kBob, "--into", out, "--blame", "last", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Task task = load_task_file(out);
  EXPECT_EQ(task.subtasks[task.subtask_index("xy")].module(Mode::Autonomous)->p, 1.0);  // 0 failures of 4
  EXPECT_EQ(task.subtasks[task.subtask_index("select")].module(Mode::Autonomous)->p, 0.75);
  EXPECT_EQ(testing::run_process(VAP_PLAN_EXE, {out}).exit_code, 0);
}

TEST_F(VapStatsInto, RandomDamagedFilesThroughTheExecutable) {
  const std::string base = testing::read_file(fs::path(kAlice) / "events.jsonl");
  std::mt19937_64 rng(99);
  for (int c = 0; c < 20; ++c) {
    std::string text = base;
    for (int k = 0; k < 10; ++k) text[rng() % text.size()] = static_cast<char>(rng() % 256);
    const std::string file = write("damaged.jsonl", text);
    const ProcessResult r = run_stats({file, "--json", "--by", "subject"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const OrderedJson j = OrderedJson::parse(r.out);
    EXPECT_EQ(j["format"], "vap-stats/1");
    const ProcessResult strict = run_stats({file, "--strict"});
    EXPECT_TRUE(strict.exit_code == 0 || strict.exit_code == 2);
  }
}

}  // namespace
}  // namespace vap::planner
