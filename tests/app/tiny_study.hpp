// A tiny real study run by the vap-study binary (both modes), checked with
// the real vap-plan and vap-stats: the shared part of study_test.cpp (--fast)
// and study_ros_test.cpp (the ROS mode). VAP_PLAN_EXE and VAP_STATS_EXE are
// the test binary's compile definitions.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace vap::test_support {

namespace fs = std::filesystem;
using nlohmann::json;

// Seed 5, one calibration trial per mode, one trial at level 0 and at level 5,
// trials stopped after a simulated minute (the tests' time budget); the
// number of subjects is the test's.
inline const std::string kTinyStudyArgs =
    "--seed 5 --trials-per-mode 1 --trials-per-level 1 --levels 0,5 --max-trial-s 60";

inline std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

struct Outcome {
  int code = -1;
  std::string out, err;
};

// Runs a command line through the shell; its exit code and output.
inline Outcome run(const std::string& command, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const int status = std::system((command + " >" + out.string() + " 2>" + err.string()).c_str());
  Outcome r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

// The --eval argument of vap-plan for a level's autonomous subtasks.
inline std::string eval_plan(const json& autonomous) {
  std::string plan;
  for (const json& id : autonomous) plan += (plan.empty() ? "" : ",") + id.get<std::string>() + "=autonomous";
  return plan.empty() ? "xy=manual" : plan;
}

// Each level's prediction is what vap-plan says of the level's plan on the
// estimated task (null when the plan is infeasible: a module estimated never
// to succeed), and the errors follow from it.
inline void expect_predictions_match_vap_plan(const json& s, const fs::path& out, const fs::path& tmp) {
  const json& levels = s.at("levels");
  ASSERT_EQ(levels.size(), 2u);
  double abs_sum = 0.0;
  int with_error = 0;
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const json& l = levels[k];
    EXPECT_EQ(l.at("level"), static_cast<int>(5 * k));
    EXPECT_EQ(l.at("autonomous").size(), 5 * k);
    // With one trial per mode an interval need not hold the point estimate
    // (a module seen once succeeding has p = 1, its posterior less), so
    // only its order is checked.
    EXPECT_LE(l.at("predicted_ci")[0].get<double>(), l.at("predicted_ci")[1].get<double>());
    EXPECT_EQ(l.at("trials"), 1);
    const double measured = l.at("measured_mean").get<double>();
    EXPECT_GT(measured, 0.0);
    const Outcome plan = run(std::string(VAP_PLAN_EXE) + " " + (out / "estimated-task.yaml").string() + " --eval " +
                                 eval_plan(l.at("autonomous")) + " --json",
                             tmp);
    ASSERT_EQ(plan.code, 0) << plan.err;
    const json expected = json::parse(plan.out).at("expected_cost");
    if (expected.is_null()) {
      EXPECT_TRUE(l.at("predicted").is_null()) << k;
      EXPECT_TRUE(l.at("error_pct").is_null()) << k;
      continue;
    }
    const double predicted = l.at("predicted").get<double>();
    EXPECT_NEAR(expected.get<double>(), predicted, 1e-9 * predicted) << k;
    EXPECT_NEAR(l.at("error_pct").get<double>(), 100.0 * (measured - predicted) / measured, 1e-6);
    abs_sum += std::abs(l.at("error_pct").get<double>());
    ++with_error;
  }
  if (with_error > 0) {
    EXPECT_NEAR(s.at("mean_abs_error_pct").get<double>(), abs_sum / with_error, 1e-6);
  }
}

// The assumption table: an entry is testable exactly when its detail does not
// say otherwise, and the subtasks the bin-picking graph runs at two or more
// nodes each have a node test per mode: xy, yaw, select and height (4), and
// in the cluttered study's graph the grasp too (5). The autonomous selector
// only ever runs at n_select (autonomous xy needs the selection first), so
// its node test cannot be made.
inline void expect_assumption_entries(const json& s, int subtasks_at_several_nodes) {
  int node_tests = 0;
  for (const json& a : s.at("assumptions")) {
    const std::string detail = a.at("detail");
    EXPECT_EQ(a.at("testable").get<bool>(), detail.find("not testable") == std::string::npos) << a.dump();
    if (a.at("test") != "node (Fisher)") continue;
    ++node_tests;
    if (a.at("module") != "select (autonomous)") continue;
    EXPECT_FALSE(a.at("testable").get<bool>());
    EXPECT_NE(detail.find("at n_select_after_xy 0 ok / 0 failed"), std::string::npos) << detail;
  }
  EXPECT_EQ(node_tests, 2 * subtasks_at_several_nodes);
}

// The output of a tiny study of `subjects` subjects on the bundled protocol
// `profile` in `mode`: its schema, the predictions, and sessions that
// vap-stats reads without a bad line. `err` is vap-study's stderr.
inline void expect_tiny_study(const fs::path& out, const fs::path& tmp, const std::string& profile,
                              const std::string& mode, int subjects, const std::string& err) {
  EXPECT_NE(err.find("vap-study: validation: trial 2/2"), std::string::npos) << err;
  const json s = json::parse(read_file(out / "study.json"));
  EXPECT_EQ(s.at("format"), "vap-study/1");
  // The cluttered protocol: its own graph (who chose the object) and four
  // mixed calibration plans per subject beside all-manual and all-autonomous.
  const bool cluttered = profile == "cluttered";
  const int calibration_trials = (cluttered ? 6 : 2) * subjects;
  EXPECT_EQ(s.at("task"), "bin-picking-" + profile + (cluttered ? "-study" : "-trial3"));
  EXPECT_EQ(s.at("calibration").at("mixed"),
            cluttered ? json::parse(R"([["xy", "yaw", "height", "grasp"], ["grasp"], ["xy", "yaw", "height"],
                                            ["xy", "yaw", "select", "height"]])")
                      : json::array());
  EXPECT_EQ(s.at("mode"), mode);
  EXPECT_EQ(s.at("seed"), 5);
  EXPECT_EQ(s.at("estimated_task"), "estimated-task.yaml");
  json sessions = json::array();
  std::string calibration;
  for (int i = 1; i <= subjects; ++i) {
    const std::string name = "calibration/s0" + std::to_string(i);
    sessions.push_back(name);
    calibration += " " + (out / name).string();
  }
  EXPECT_EQ(s.at("calibration").at("sessions"), sessions);
  EXPECT_EQ(s.at("calibration").at("trials"), calibration_trials);
  expect_predictions_match_vap_plan(s, out, tmp);
  EXPECT_GE(s.at("predicted_optimum").get<int>(), 0);
  EXPECT_GE(s.at("measured_optimum").get<int>(), 0);
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_TRUE(fs::exists(out / "cost-curves.png"));
  expect_assumption_entries(s, cluttered ? 5 : 4);

  const Outcome calib = run(std::string(VAP_STATS_EXE) + " --strict --json" + calibration, tmp);
  ASSERT_EQ(calib.code, 0) << calib.err;
  EXPECT_EQ(json::parse(calib.out).at("trials"), calibration_trials);
  std::string validation;
  for (const fs::directory_entry& d : fs::directory_iterator(out / "validation")) validation += " " + d.path().string();
  const Outcome valid = run(std::string(VAP_STATS_EXE) + " --strict --json" + validation, tmp);
  ASSERT_EQ(valid.code, 0) << valid.err;
  EXPECT_EQ(json::parse(valid.out).at("levels").size(), 2u);
}

}  // namespace vap::test_support
