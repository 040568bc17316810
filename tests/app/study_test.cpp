// The study runner: its steps on hand-made data (estimation from recorded
// sessions, prediction, intervals, summary), and vap-study itself run as a
// binary on a tiny real study, checked with the real vap-plan and vap-stats.

#include "study/study.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"
#include "study/protocol.hpp"
#include "tiny_study.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
namespace study = vap::study;
namespace planner = vap::planner;
using vap::test_support::Outcome;
using vap::test_support::read_file;
using vap::test_support::run;

namespace {

const std::string kResources = VAP_RESOURCES_DIR;

void write_file(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("vap-study-test-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" +
            std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// One switchable subtask; a failure pays 1 and restarts.
const char* const kOnePickTask = R"(format: vap-task/1
name: one-pick
cost_unit: s
subtasks:
  - id: pick
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.9, cost: 1}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: n_pick}]
    - id: n_pick
      subtask: pick
      next: [{to: G}]
      on_failure: {cost: 1, goto: S}
    - id: G
)";

std::string trial(int n, int level, const std::vector<std::pair<std::string, double>>& runs,
                  const std::string& node = "n_pick") {
  const char* mode = level == 0 ? "manual" : "autonomous";
  std::ostringstream os;
  double t = 10.0 * n, total = 0.0;
  os << R"({"event":"trial_start","t":)" << t << R"(,"trial":)" << n << R"(,"level":)" << level
     << R"(,"planner":"fixed","plan":{"pick":")" << mode << "\"}}\n";
  for (const auto& [outcome, duration] : runs) {
    t += duration;
    total += duration;
    os << R"({"event":"module_end","t":)" << t << R"(,"trial":)" << n << R"(,"node":")" << node
       << R"(","subtask":"pick","mode":")" << mode << R"(","outcome":")" << outcome << R"(","duration":)" << duration
       << "}\n";
  }
  os << R"({"event":"trial_end","t":)" << t << R"(,"trial":)" << n << R"(,"outcome":"success","duration":)" << total
     << "}\n";
  return os.str();
}

// A hand-made calibration: one subject, two all-manual trials (the first is
// practice: 8 s; the second a hard fault of 3 s, then a soft error of 4 s and
// a success of 6 s) and two all-autonomous ones (2 s and 4 s).
study::Protocol one_pick_protocol(const fs::path& dir, int estimate_from_trial) {
  write_file(dir / "one-pick.yaml", kOnePickTask);
  write_file(dir / "calibration" / "s01" / "events.jsonl",
             trial(1, 0, {{"success", 8}}) + trial(2, 1, {{"success", 2}}) +
                 trial(3, 0, {{"hard_fault", 3}, {"soft_error", 4}, {"success", 6}}) + trial(4, 1, {{"success", 4}}));
  study::Protocol p;
  p.task_path = (dir / "one-pick.yaml").string();
  p.task_text = planner::read_task_text(p.task_path);
  p.task = planner::parse_task(p.task_text, p.task_path);
  p.calibration.trials_per_mode = 2;
  p.calibration.estimate_from_trial = estimate_from_trial;
  p.validation.levels = {0, 1};
  return p;
}

const planner::Module& module(const planner::Task& task, planner::Mode mode) {
  return *task.subtasks.at(0).module(mode);
}

}  // namespace

TEST(StudySteps, EstimatesSkipThePracticeTrialsOfTheManualMode) {
  TempDir tmp;
  const study::Protocol p = one_pick_protocol(tmp.path, 2);
  ASSERT_EQ(planner::read_sessions({(tmp.path / "calibration" / "s01").string()}).trials.size(), 4u);
  const std::string out = (tmp.path / "estimated-task.yaml").string();
  const study::EstimatedTask e = study::estimate_task(p, {(tmp.path / "calibration" / "s01").string()}, out);
  EXPECT_EQ(e.trials, 4);
  EXPECT_EQ(e.trials_used, 3);  // the first all-manual trial is practice
  // Manual, trial 3: the hard fault (3 s), then the soft error (4 s) folded
  // into its retry (6 s), one execution of 10 s that succeeded
  // (vap-stats --soft-errors fold).
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).p, 0.5);
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).cost, 6.5);
  // Autonomous: both trials count.
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Autonomous).p, 1.0);
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Autonomous).cost, 3.0);
  // The file on disk is the task the study plans on.
  const planner::Task reread = planner::load_task_file(out);
  EXPECT_DOUBLE_EQ(module(reread, planner::Mode::Manual).cost, 6.5);
}

TEST(StudySteps, EstimatesFromTheFirstTrialUseEveryTrial) {
  TempDir tmp;
  const study::Protocol p = one_pick_protocol(tmp.path, 1);
  const study::EstimatedTask e =
      study::estimate_task(p, {(tmp.path / "calibration" / "s01").string()}, (tmp.path / "e.yaml").string());
  EXPECT_EQ(e.trials_used, 4);
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).p, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).cost, 7.0);  // 8 s, 3 s and 4 + 6 s
}

TEST(StudySteps, PredictionsAreTheEstimatedTasksExpectedCosts) {
  TempDir tmp;
  const study::Protocol p = one_pick_protocol(tmp.path, 2);
  const study::EstimatedTask e =
      study::estimate_task(p, {(tmp.path / "calibration" / "s01").string()}, (tmp.path / "e.yaml").string());
  const std::vector<study::LevelResult> levels = study::predict_levels(p, e, 500, 3);
  ASSERT_EQ(levels.size(), 2u);
  // One module that restarts after failing at cost R: E = c/p + R (1-p)/p.
  EXPECT_EQ(levels[0].level, 0);
  EXPECT_TRUE(levels[0].autonomous.empty());
  EXPECT_NEAR(levels[0].predicted, 6.5 / 0.5 + 1.0 * 0.5 / 0.5, 1e-9);
  EXPECT_EQ(levels[1].autonomous, std::vector<std::string>{"pick"});
  EXPECT_NEAR(levels[1].predicted, 3.0, 1e-9);
  for (const study::LevelResult& l : levels) {
    EXPECT_LE(l.predicted_ci.low, l.predicted) << l.level;
    EXPECT_GE(l.predicted_ci.high, l.predicted) << l.level;
  }
  EXPECT_LT(levels[0].predicted_ci.low, levels[0].predicted_ci.high);  // two manual executions leave it uncertain
}

// The pick from the left or from the right: one subtask at two nodes, a
// failure pays 1 and restarts.
const char* const kTwoWayTask = R"(format: vap-task/1
name: two-way
subtasks:
  - id: pick
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.9, cost: 1}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next:
        - {to: n_left}
        - {to: n_right}
    - id: n_left
      subtask: pick
      next: [{to: G}]      # from the left
      on_failure: {cost: 1, goto: S}
    - id: n_right
      subtask: pick
      next:
        - to: G            # from the right
      on_failure: {cost: 1, goto: S}
    - id: G
)";

// Manual: at n_left a hard fault (3 s) then a success (5 s); at n_right two
// successes (4 s, 6 s). Autonomous: at n_left a success (2 s); at n_right a
// hard fault (1 s) then a success (2 s).
study::Protocol two_way_protocol(const fs::path& dir, bool per_node) {
  write_file(dir / "two-way.yaml", kTwoWayTask);
  write_file(dir / "calibration" / "s01" / "events.jsonl",
             trial(1, 0, {{"hard_fault", 3}, {"success", 5}}, "n_left") + trial(2, 1, {{"success", 2}}, "n_left") +
                 trial(3, 0, {{"success", 4}}, "n_right") +
                 trial(4, 1, {{"hard_fault", 1}, {"success", 2}}, "n_right") +
                 trial(5, 0, {{"success", 6}}, "n_right"));
  study::Protocol p;
  p.task_path = (dir / "two-way.yaml").string();
  p.task_text = planner::read_task_text(p.task_path);
  p.task = planner::parse_task(p.task_text, p.task_path);
  p.calibration.trials_per_mode = 3;
  p.calibration.per_node = per_node;
  p.validation.levels = {0, 1};
  return p;
}

TEST(StudySteps, PerNodeWritesEachNodesSuccessOnItsEdges) {
  TempDir tmp;
  const std::string out = (tmp.path / "estimated-task.yaml").string();
  const study::EstimatedTask e =
      study::estimate_task(two_way_protocol(tmp.path, true), {(tmp.path / "calibration" / "s01").string()}, out);
  ASSERT_EQ(e.node_evidence.size(), 4u);
  EXPECT_EQ(e.node_evidence[0].node, "n_left");
  EXPECT_EQ(e.node_evidence[1].mode, planner::Mode::Manual);
  EXPECT_EQ(e.node_evidence[1].n, 2);
  EXPECT_EQ(e.node_evidence[1].failures, 1);
  // The modules keep the pooled estimates; the edges carry each node's.
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).p, 0.75);
  const std::string text = read_file(out);
  EXPECT_NE(text.find("edge p per node where a subtask runs at several nodes"), std::string::npos) << text;
  EXPECT_NE(text.find("next: [{to: G, p: {autonomous: 1.0, manual: 0.5}}]      # from the left"), std::string::npos)
      << text;
  EXPECT_NE(text.find("        - to: G            # from the right\n          p: {autonomous: 0.5, manual: 1.0}\n"),
            std::string::npos)
      << text;
  const planner::Task reread = planner::load_task_file(out);
  EXPECT_EQ(reread.nodes[2].groups[0].edges[0].p, (std::array<double, 2>{0.5, 1.0}));

  // Each level's plan takes the better node: manual from the right (p 1,
  // 4.5 s), autonomous from the left (p 1, 5/3 s).
  study::Protocol p = two_way_protocol(tmp.path, true);
  const std::vector<study::LevelResult> levels = study::predict_levels(p, e, 500, 3);
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_NEAR(levels[0].predicted, 4.5, 1e-9);
  EXPECT_NEAR(levels[1].predicted, 5.0 / 3.0, 1e-9);
  // Never seen failing at its node, each plan's p is drawn below 1: the interval lies above the point.
  for (const study::LevelResult& l : levels) EXPECT_GT(l.predicted_ci.high, l.predicted) << l.level;
}

// A group with its author's own edge p keeps it, and the estimation says so
// (in report.md and on stderr).
TEST(StudySteps, AGroupWithItsAuthorsEdgePIsKeptAndWarnedAbout) {
  TempDir tmp;
  study::Protocol p = two_way_protocol(tmp.path, true);
  std::string text = kTwoWayTask;
  const std::string right = "        - to: G            # from the right\n";
  text.replace(text.find(right), right.size(), "        - {to: G, p: {autonomous: 0.8, manual: 0.7}}\n");
  write_file(tmp.path / "two-way.yaml", text);
  p.task_text = planner::read_task_text(p.task_path);
  p.task = planner::parse_task(p.task_text, p.task_path);
  const study::EstimatedTask e =
      study::estimate_task(p, {(tmp.path / "calibration" / "s01").string()}, (tmp.path / "e.yaml").string());
  // The fixture's session has no session.json: the reader's warning comes too.
  ASSERT_EQ(e.warnings.size(), 2u) << testing::PrintToString(e.warnings);
  EXPECT_NE(e.warnings[0].find("cannot read session.json"), std::string::npos) << e.warnings[0];
  EXPECT_EQ(e.warnings[1].rfind("group 1 of node 'n_right' (line 22) gives its own edge p", 0), 0u) << e.warnings[1];
  EXPECT_EQ(e.task.nodes[2].groups[0].edges[0].p, (std::array<double, 2>{0.8, 0.7}));
}

// The estimates go into the text the protocol loaded: a task file edited
// while the calibration ran (two lines more above the modules) does not
// throw the value locations off.
TEST(StudySteps, EstimatesGoIntoTheTaskTextTheProtocolLoaded) {
  TempDir tmp;
  const study::Protocol p = two_way_protocol(tmp.path, false);
  write_file(tmp.path / "two-way.yaml", "# edited\n# meanwhile\n" + std::string(kTwoWayTask));
  const std::string out = (tmp.path / "estimated-task.yaml").string();
  const study::EstimatedTask e = study::estimate_task(p, {(tmp.path / "calibration" / "s01").string()}, out);
  EXPECT_DOUBLE_EQ(module(e.task, planner::Mode::Manual).p, 0.75);
  EXPECT_EQ(read_file(out).find("# meanwhile"), std::string::npos);
}

TEST(StudySteps, WithoutPerNodeTheModulesPooledPStands) {
  TempDir tmp;
  const std::string out = (tmp.path / "estimated-task.yaml").string();
  const study::EstimatedTask e =
      study::estimate_task(two_way_protocol(tmp.path, false), {(tmp.path / "calibration" / "s01").string()}, out);
  EXPECT_TRUE(e.node_evidence.empty());
  EXPECT_EQ(read_file(out).find("p: {"), std::string::npos);
  // Manual: E = c / p + R (1 - p) / p with the pooled p = 0.75 and c = 4.5 s.
  const std::vector<study::LevelResult> levels = study::predict_levels(two_way_protocol(tmp.path, false), e, 500, 3);
  EXPECT_NEAR(levels[0].predicted, 4.5 / 0.75 + 0.25 / 0.75, 1e-9);
}

TEST(StudySteps, TIntervalUsesStudentsQuantile) {
  // t(0.975, 4) = 2.776 (any table of Student's t); half width t * s / sqrt(n).
  const study::RangeCi ci = study::t_interval(10.0, 4.0, 5);
  EXPECT_NEAR(ci.low, 10.0 - 2.7764 * 2.0 / std::sqrt(5.0), 1e-3);
  EXPECT_NEAR(ci.high, 10.0 + 2.7764 * 2.0 / std::sqrt(5.0), 1e-3);
  const study::RangeCi one = study::t_interval(7.0, std::nan(""), 1);
  EXPECT_EQ(one.low, 7.0);
  EXPECT_EQ(one.high, 7.0);
}

// Two validation trials of 1 s and 30 s: mean 15.5 s, t(0.975, 1) = 12.706
// (any table of Student's t), s = 20.506 s, half width 184.2 s: the interval
// is cut at 0 below, its top is as the t interval says.
TEST(StudySteps, MeasuredIntervalsAreNeverBelowZero) {
  TempDir tmp;
  write_file(tmp.path / "validation" / "s01" / "events.jsonl",
             trial(1, 0, {{"success", 1}}) + trial(2, 0, {{"success", 30}}));
  study::LevelResult level;
  level.level = 0;
  std::vector<study::LevelResult> levels = {level};
  study::measure_levels({(tmp.path / "validation" / "s01").string()}, planner::parse_task(kOnePickTask, "t.yaml"),
                        levels);
  EXPECT_EQ(levels[0].trials, 2);
  EXPECT_DOUBLE_EQ(levels[0].measured_mean, 15.5);
  EXPECT_EQ(levels[0].measured_ci.low, 0.0);
  EXPECT_NEAR(levels[0].measured_ci.high, 15.5 + 12.706 * 20.506 / std::sqrt(2.0), 0.1);
}

TEST(StudySteps, SummaryErrorsAndOptima) {
  study::StudyResult r;
  auto level = [](int l, double predicted, int trials, double measured) {
    study::LevelResult x;
    x.level = l;
    x.predicted = predicted;
    x.trials = trials;
    x.measured_mean = measured;
    return x;
  };
  r.levels = {level(0, 30, 2, 33), level(1, 25, 2, 24), level(2, 28, 2, 30), level(3, 20, 0, 0),
              level(4, std::numeric_limits<double>::infinity(), 2, 50)};
  study::summarise(r);
  EXPECT_NEAR(r.levels[0].error_pct, 100.0 * 3 / 33, 1e-9);
  EXPECT_NEAR(r.levels[1].error_pct, -100.0 / 24, 1e-9);
  EXPECT_NEAR(r.levels[2].error_pct, 100.0 * 2 / 30, 1e-9);
  EXPECT_NEAR(r.mean_abs_error_pct, (100.0 * 3 / 33 + 100.0 / 24 + 100.0 * 2 / 30) / 3, 1e-9);
  EXPECT_TRUE(std::isnan(r.levels[3].error_pct));  // not measured
  EXPECT_TRUE(std::isnan(r.levels[4].error_pct));  // infeasible prediction: no error, not in the mean
  EXPECT_EQ(r.predicted_optimum, 3);               // predicted even where nothing was measured
  EXPECT_EQ(r.measured_optimum, 1);
}

// Ten trials at each of two levels: durations with sd 30 s about a mean of
// 40 s and sd 3 s about 20 s. Exact predictions would be off by sqrt(2/pi)
// standard errors: 100 * 0.79788 * 30 / sqrt(10) / 40 = 18.92% and
// 100 * 0.79788 * 3 / sqrt(10) / 20 = 3.78%, 11.35% on average; 10 * 1.1354^2 =
// 12.9, so 13 trials per level would bring it to 10%. Level 0's prediction
// (45) lies inside its measured interval, level 1's (25) outside.
TEST(StudySteps, SummarySaysWhatTheValidationsOwnSamplingExplains) {
  study::StudyResult r;
  study::LevelResult a;
  a.level = 0;
  a.predicted = 45;
  a.trials = 10;
  a.measured_mean = 40;
  a.measured_sd = 30;
  a.measured_ci = {18.5, 61.5};
  study::LevelResult b = a;
  b.level = 1;
  b.predicted = 25;
  b.measured_mean = 20;
  b.measured_sd = 3;
  b.measured_ci = {17.9, 22.1};
  r.levels = {a, b};
  study::summarise(r);
  EXPECT_NEAR(r.sampling_error_pct, 11.354, 1e-3);
  EXPECT_EQ(r.trials_for_10pct, 13);
  EXPECT_EQ(r.predictions_inside_measured_ci, 1);
}

TEST(StudySteps, QuickAndOverridesResizeTheProtocol) {
  study::Protocol p;
  p.calibration.estimate_from_trial = 3;
  study::StudyOptions o;
  o.quick = true;
  study::Protocol q = study::sized_protocol(p, o);
  EXPECT_EQ(q.subjects, 5);
  EXPECT_EQ(q.calibration.trials_per_mode, 3);
  EXPECT_EQ(q.validation.trials_per_level, 5);
  EXPECT_EQ(q.calibration.estimate_from_trial, 3);
  o.subjects = 2;
  o.trials_per_mode = 1;
  o.trials_per_level = 1;
  o.seed = 42;
  q = study::sized_protocol(p, o);
  EXPECT_EQ(q.subjects, 2);
  EXPECT_EQ(q.calibration.trials_per_mode, 1);
  EXPECT_EQ(q.calibration.estimate_from_trial, 1);  // capped: there is no third trial
  EXPECT_EQ(q.validation.trials_per_level, 1);
  EXPECT_EQ(q.seed, 42u);
}

TEST(StudySteps, LevelsAndTrialLimitOverridesAreChecked) {
  study::Protocol p = study::load_protocol(kResources + "/studies/bin-picking-uncluttered.yaml");
  ASSERT_EQ(p.task.switchable().size(), 5u);
  study::StudyOptions o;
  o.levels = std::vector<int>{5, 0};
  o.max_trial_s = 60.0;
  const study::Protocol q = study::sized_protocol(p, o);
  EXPECT_EQ(q.validation.levels, (std::vector<int>{0, 5}));  // ascending
  EXPECT_EQ(q.max_trial_s, 60.0);
  const std::vector<std::pair<std::vector<int>, std::string>> bad = {
      {{0, 6}, "level 6 is outside 0..5"}, {{2, 2}, "level 2 given twice"}, {{}, "no validation level"}};
  for (const auto& [levels, message] : bad) {
    o.levels = levels;
    try {
      study::sized_protocol(p, o);
      ADD_FAILURE() << message;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  o.levels.reset();
  o.max_trial_s = 0.0;
  EXPECT_THROW(study::sized_protocol(p, o), std::invalid_argument);
}

// The bundled cluttered protocol's rounds: the mixed plans only in the
// counted third round, after the all-or-nothing pair, on scenes of their own.
TEST(StudySteps, MixedCalibrationPlansRunInTheCountedRoundsOnly) {
  const study::Protocol p = study::load_protocol(kResources + "/studies/bin-picking-cluttered.yaml");
  const planner::Task& task = p.task;
  const int select = task.subtask_index("select"), grasp = task.subtask_index("grasp");
  for (int k = 0; k < 2; ++k) EXPECT_EQ(study::calibration_round(p, 4, k).size(), 2u) << k;
  const std::vector<study::TrialSpec> round = study::calibration_round(p, 4, 2);
  ASSERT_EQ(round.size(), 6u);
  EXPECT_EQ(round[0].plan, planner::all_manual_plan(task));
  EXPECT_EQ(round[1].plan, planner::plan_with_autonomous(task, task.switchable()));
  for (int s = 0; s < static_cast<int>(task.subtasks.size()); ++s) {
    EXPECT_EQ(round[2].plan[s], s == select ? planner::Mode::Manual : planner::Mode::Autonomous) << s;
    EXPECT_EQ(round[3].plan[s], s == grasp ? planner::Mode::Autonomous : planner::Mode::Manual) << s;
    EXPECT_EQ(round[4].plan[s], s == grasp || s == select ? planner::Mode::Manual : planner::Mode::Autonomous) << s;
    EXPECT_EQ(round[5].plan[s], s == grasp ? planner::Mode::Manual : planner::Mode::Autonomous) << s;
  }
  EXPECT_EQ(round[2].info.level, 4);
  EXPECT_EQ(round[3].info.level, 1);
  EXPECT_EQ(round[0].scene_seed, study::derive_seed(1, 1, 4, 4));
  EXPECT_EQ(round[1].scene_seed, study::derive_seed(1, 1, 4, 5));
  EXPECT_EQ(round[2].scene_seed, study::derive_seed(1, 1, 4, (std::uint64_t{1} << 32) + 2));
  EXPECT_EQ(round[3].scene_seed, study::derive_seed(1, 1, 4, (std::uint64_t{2} << 32) + 2));
  EXPECT_EQ(round[5].scene_seed, study::derive_seed(1, 1, 4, (std::uint64_t{4} << 32) + 2));
  for (const study::TrialSpec& t : round) {
    EXPECT_EQ(t.practice, 3);
    EXPECT_EQ(t.branch_rotation, 4 * 3 + 2);
    EXPECT_EQ(t.info.planner, "fixed");
  }
}

TEST(StudySteps, DerivedSeedsDependOnEveryPart) {
  EXPECT_EQ(study::derive_seed(1, 2, 3, 4), study::derive_seed(1, 2, 3, 4));
  EXPECT_NE(study::derive_seed(1, 2, 3, 4), study::derive_seed(2, 2, 3, 4));
  EXPECT_NE(study::derive_seed(1, 2, 3, 4), study::derive_seed(1, 3, 3, 4));
  EXPECT_NE(study::derive_seed(1, 2, 3, 4), study::derive_seed(1, 2, 4, 4));
  EXPECT_NE(study::derive_seed(1, 2, 3, 4), study::derive_seed(1, 2, 3, 5));
  EXPECT_NE(study::derive_seed(1, 2, 3, 4), study::derive_seed(1, 2, 4, 3));
}

TEST(StudySteps, ProgressLine) {
  study::Progress p;
  p.phase = "validation";
  p.done = 3;
  p.total = 10;
  p.elapsed_s = 42;
  p.remaining_s = 3725;
  EXPECT_EQ(study::progress_line(p), "vap-study: validation: trial 3/10, elapsed 0:42, remaining ~1:02:05");
}

// ---- vap-study, the binary

TEST(StudyCli, HelpDescribesBothModesAndTheirOptionsAreChecked) {
  TempDir tmp;
  const Outcome help = run(std::string(VAP_STUDY_EXE) + " --help", tmp.path);
  EXPECT_EQ(help.code, 0);
  for (const char* text : {"ROS mode (the default)", "--fast", "--real-time-factor", "NOT bit-reproducible",
                           "One subject's rig at a time", "virtual joystick", "130"}) {
    EXPECT_NE(help.out.find(text), std::string::npos) << text << "\n" << help.out;
  }
  const std::string protocol = kResources + "/studies/bin-picking-uncluttered.yaml";
  const Outcome both = run(
      std::string(VAP_STUDY_EXE) + " " + protocol + " --fast --real-time-factor 2 --out " + (tmp.path / "o").string(),
      tmp.path);
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.err.find("--real-time-factor is for the ROS mode"), std::string::npos) << both.err;
  const Outcome zero =
      run(std::string(VAP_STUDY_EXE) + " " + protocol + " --real-time-factor 0 --out " + (tmp.path / "o").string(),
          tmp.path);
  EXPECT_EQ(zero.code, 2);
  EXPECT_NE(zero.err.find("--real-time-factor"), std::string::npos) << zero.err;
  EXPECT_FALSE(fs::exists(tmp.path / "o"));
}

// The ROS mode runs vap-sim-robot from vap-study's own folder: a vap-study
// without it says so and exits 1, before starting anything.
TEST(StudyCli, RosModeWithoutTheSimulatorNextToItExitsOne) {
  TempDir tmp;
  fs::copy_file(VAP_STUDY_EXE, tmp.path / "vap-study");
  const Outcome r = run((tmp.path / "vap-study").string() + " " + kResources +
                            "/studies/bin-picking-uncluttered.yaml --out " + (tmp.path / "o").string(),
                        tmp.path);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find((tmp.path / "vap-sim-robot").string() + " does not exist"), std::string::npos) << r.err;
}

TEST(StudyCli, BadProtocolsAndFoldersExitTwo) {
  TempDir tmp;
  write_file(tmp.path / "p.yaml", "format: vap-study/1\nsubjects: 3\n");
  const Outcome bad = run(
      std::string(VAP_STUDY_EXE) + " " + (tmp.path / "p.yaml").string() + " --fast --out " + (tmp.path / "o").string(),
      tmp.path);
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err.rfind((tmp.path / "p.yaml").string() + ":1: task: missing", 0), 0u) << bad.err;

  write_file(tmp.path / "full" / "x", "");
  const Outcome full = run(std::string(VAP_STUDY_EXE) + " " + kResources +
                               "/studies/bin-picking-uncluttered.yaml --fast --out " + (tmp.path / "full").string(),
                           tmp.path);
  EXPECT_EQ(full.code, 2);
  EXPECT_NE(full.err.find("is not empty"), std::string::npos) << full.err;

  const Outcome usage = run(std::string(VAP_STUDY_EXE) + " --fast --jobs 0 x.yaml --out y", tmp.path);
  EXPECT_EQ(usage.code, 2);
  EXPECT_NE(usage.err.find("--jobs"), std::string::npos) << usage.err;

  for (const std::string levels : {"0,", "a", "0,,5", "7"}) {
    const Outcome r =
        run(std::string(VAP_STUDY_EXE) + " " + kResources + "/studies/bin-picking-uncluttered.yaml --fast --levels " +
                levels + " --out " + (tmp.path / "l").string(),
            tmp.path);
    EXPECT_EQ(r.code, 2) << levels;
    EXPECT_NE(r.err.find(levels == "7" ? "level 7 is outside 0..5" : "--levels"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(tmp.path / "l")) << levels;
  }
}

// A tiny real study end to end on each bundled protocol, resized from the
// command line: 2 subjects, 1 calibration trial per mode, 1 trial at level 0
// and at level 5, trials stopped after a simulated minute (the test's time
// budget).
class TinyStudy : public ::testing::TestWithParam<std::string> {};

TEST_P(TinyStudy, MatchesVapPlanAndLoadsInVapStats) {
  TempDir tmp;
  const fs::path out = tmp.path / "study";
  const Outcome r = run(std::string(VAP_STUDY_EXE) + " " + kResources + "/studies/bin-picking-" + GetParam() +
                            ".yaml --fast --subjects 2 " + vap::test_support::kTinyStudyArgs + " --out " + out.string(),
                        tmp.path);
  ASSERT_EQ(r.code, 0) << r.err;
  vap::test_support::expect_tiny_study(out, tmp.path, GetParam(), "fast", 2, r.err);
}

INSTANTIATE_TEST_SUITE_P(BundledProtocols, TinyStudy, ::testing::Values("uncluttered", "cluttered"));

// Ctrl-C: the running trials abort, what finished stays recorded, and the
// report of what ran is written; exit 128 + SIGINT.
TEST(StudyCli, SigintWritesTheReportOfWhatRan) {
  TempDir tmp;
  const fs::path out = tmp.path / "study";
  const Outcome r = run("timeout --preserve-status -s INT 15 " + std::string(VAP_STUDY_EXE) + " " + kResources +
                            "/studies/bin-picking-cluttered.yaml --fast --out " + out.string(),
                        tmp.path);
  ASSERT_EQ(r.code, 130) << r.err;
  const json s = json::parse(read_file(out / "study.json"));
  EXPECT_EQ(s.at("format"), "vap-study/1");
  const Outcome stats =
      run(std::string(VAP_STATS_EXE) + " --strict " + (out / "calibration" / "s01").string(), tmp.path);
  EXPECT_EQ(stats.code, 0) << stats.err;
}
