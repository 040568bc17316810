// Study protocols (format vap-study/1): the bundled files load as written,
// and every mistake is reported as FILE:LINE: KEY.

#include "study/protocol.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using vap::study::load_protocol;
using vap::study::Protocol;
using vap::study::ProtocolError;
using vap::study::StudyPlanner;

namespace {

const std::string kResources = VAP_RESOURCES_DIR;

// A valid protocol, one key per line so that a test can break one line.
std::vector<std::string> base_lines() {
  return {
      "format: vap-study/1",                                                 // 1
      "task: " + kResources + "/tasks/bin-picking-uncluttered-trial3.yaml",  // 2
      "profile: uncluttered",                                                // 3
      "profiles_file: " + kResources + "/sim/scene-profiles.yaml",           // 4
      "subjects: {count: 4, population_seed: 7}",                            // 5
      "calibration:",                                                        // 6
      "  trials_per_mode: 2",                                                // 7
      "  estimate_from_trial: 2",                                            // 8
      "validation:",                                                         // 9
      "  planner: vap",                                                      // 10
      "  trials_per_level: 3",                                               // 11
      "  levels: [0, 2]",                                                    // 12
  };
}

struct ProtocolFile : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("vap-protocol-test-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" +
           std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  std::string write(const std::vector<std::string>& lines) const {
    const std::string path = (dir / "protocol.yaml").string();
    std::ofstream out(path);
    for (const std::string& l : lines) out << l << "\n";
    return path;
  }
  // The message of loading `lines`; "" when it loads.
  std::string error_of(const std::vector<std::string>& lines) const {
    try {
      load_protocol(write(lines));
    } catch (const ProtocolError& e) {
      return e.what();
    }
    return "";
  }
};

std::vector<std::string> with_line(std::vector<std::string> lines, int line, const std::string& text) {
  lines.at(static_cast<std::size_t>(line - 1)) = text;
  return lines;
}

}  // namespace

TEST_F(ProtocolFile, BundledProtocolsLoadAsWritten) {
  for (const std::string name : {"uncluttered", "cluttered"}) {
    const Protocol p = load_protocol(kResources + "/studies/bin-picking-" + name + ".yaml");
    EXPECT_EQ(p.name, "bin-picking-" + name);
    // The cluttered study's graph has who chose the object in it (the task file says why).
    const std::string task = "bin-picking-" + name + (name == "cluttered" ? "-study" : "-trial3");
    EXPECT_TRUE(fs::equivalent(p.task_path, kResources + "/tasks/" + task + ".yaml"));
    EXPECT_EQ(p.task.name, task);
    EXPECT_EQ(p.profile.name, name);
    EXPECT_EQ(p.subjects, 25);
    EXPECT_EQ(p.calibration.trials_per_mode, 3);
    EXPECT_EQ(p.calibration.estimate_from_trial, 3);
    EXPECT_TRUE(p.calibration.rotate_branches);
    EXPECT_TRUE(p.calibration.per_node);  // the order of lowering and rotating matters (the protocol says why)
    EXPECT_EQ(p.validation.planner, StudyPlanner::VapPlus);
    EXPECT_EQ(p.validation.trials_per_level, 10);
    EXPECT_EQ(p.validation.levels, (std::vector<int>{0, 1, 2, 3, 4, 5}));  // `all`: the task has 5 switchable
    EXPECT_EQ(p.restart_scene, vap::study::RestartScene::New);  // restarts independent (the protocol says why)
    if (name == "uncluttered") {
      EXPECT_TRUE(p.calibration.mixed.empty());
      continue;
    }
    // The operator selects and the robot does the rest; the robot grasps and
    // the operator does the rest; the robot lowers, the operator selects (or
    // not) and grasps.
    const int xy = p.task.subtask_index("xy"), yaw = p.task.subtask_index("yaw"),
              select = p.task.subtask_index("select"), height = p.task.subtask_index("height"),
              grasp = p.task.subtask_index("grasp");
    EXPECT_EQ(p.calibration.mixed,
              (std::vector<std::vector<int>>{
                  {xy, yaw, height, grasp}, {grasp}, {xy, yaw, height}, {xy, yaw, select, height}}));
  }
}

// calibration.mixed: each entry names its manual or its autonomous subtasks;
// the plan is kept as its autonomous subtasks in task order (the uncluttered
// trial-3 task: xy 0, yaw 1, select 2, height 3, grasp 4).
TEST_F(ProtocolFile, MixedCalibrationPlansNameTheirManualOrAutonomousSubtasks) {
  EXPECT_TRUE(load_protocol(write(base_lines())).calibration.mixed.empty());  // the thesis: all or nothing
  std::vector<std::string> lines = base_lines();
  lines.insert(lines.begin() + 8, {"  mixed:", "    - manual: [height, select]", "    - autonomous: [grasp, xy]"});
  EXPECT_EQ(load_protocol(write(lines)).calibration.mixed, (std::vector<std::vector<int>>{{0, 1, 4}, {0, 4}}));
  const std::string file = (dir / "protocol.yaml").string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"    - manual: [lift]",
       ":10: calibration.mixed[0].manual: 'lift' is not a subtask of bin-picking-uncluttered-trial3"},
      {"    - manual: [select, select]", ":10: calibration.mixed[0].manual: 'select' given twice"},
      {"    - manual: []", ":10: calibration.mixed[0].manual: expected a list of subtask ids"},
      {"    - manual: select", ":10: calibration.mixed[0].manual: expected a list of subtask ids"},
      {"    - manual: [xy, yaw, select, height, grasp]",
       ":10: calibration.mixed[0].manual: names every switchable subtask: that is the all-manual plan, run anyway"},
      {"    - {manual: [xy], autonomous: [yaw]}",
       ":10: calibration.mixed[0]: expected one of manual: [...] or autonomous: [...]"},
      {"    - robot: [xy]", ":10: calibration.mixed[0].robot: unknown key"},
      {"    - autonomous: [yaw, grasp]", ":11: calibration.mixed[1]: the same plan as an earlier entry"}};
  for (const auto& [line, message] : bad) {
    std::vector<std::string> broken = lines;
    if (line.find("[yaw, grasp]") != std::string::npos) {
      broken[10] = "    - autonomous: [grasp, yaw]";
      broken[9] = "    - manual: [xy, select, height]";
    } else {
      broken[9] = line;
    }
    EXPECT_EQ(error_of(broken), file + message) << line;
  }
  lines.erase(lines.begin() + 9, lines.begin() + 11);
  lines[8] = "  mixed: {manual: [xy]}";
  EXPECT_EQ(error_of(lines), file + ":9: calibration.mixed: expected a list of plans");
}

TEST_F(ProtocolFile, ReadsEveryKey) {
  std::vector<std::string> lines = base_lines();
  lines.push_back("  practice: 4");
  lines.push_back("seed: 99");
  lines.push_back("max_trial_s: 60");
  lines.push_back("name: dry-run");
  const Protocol p = load_protocol(write(lines));
  EXPECT_EQ(p.name, "dry-run");
  EXPECT_EQ(p.subjects, 4);
  EXPECT_EQ(p.population_seed, 7u);
  EXPECT_EQ(p.seed, 99u);
  EXPECT_EQ(p.max_trial_s, 60.0);
  EXPECT_EQ(p.calibration.trials_per_mode, 2);
  EXPECT_EQ(p.calibration.estimate_from_trial, 2);
  EXPECT_EQ(p.validation.planner, StudyPlanner::Vap);
  EXPECT_EQ(p.validation.trials_per_level, 3);
  EXPECT_EQ(p.validation.levels, (std::vector<int>{0, 2}));
  EXPECT_EQ(p.validation_practice(), 4);
}

TEST_F(ProtocolFile, PracticeDefaultsToTheEstimatedTrial) {
  const Protocol p = load_protocol(write(base_lines()));
  EXPECT_EQ(p.validation_practice(), 2);                // estimate_from_trial of line 8
  EXPECT_EQ(p.name, "bin-picking-uncluttered-trial3");  // the task's name
}

TEST_F(ProtocolFile, RelativePathsAreResolvedAgainstTheProtocolsFolder) {
  fs::create_directories(dir / "tasks");
  fs::copy_file(kResources + "/tasks/bin-picking-cluttered-trial3.yaml", dir / "tasks" / "t.yaml");
  const Protocol p = load_protocol(write(with_line(base_lines(), 2, "task: tasks/t.yaml")));
  EXPECT_TRUE(fs::equivalent(p.task_path, dir / "tasks" / "t.yaml"));
  EXPECT_EQ(p.task.name, "bin-picking-cluttered-trial3");
}

TEST_F(ProtocolFile, ErrorsNameFileLineAndKey) {
  struct Case {
    std::vector<std::string> lines;
    std::string where;  // ":LINE: KEY:"
    std::string what;
  };
  std::vector<std::string> no_task = base_lines();
  no_task.erase(no_task.begin() + 1);
  const std::vector<Case> cases = {
      {with_line(base_lines(), 1, "format: vap-study/2"), ":1: format:", "vap-study/1"},
      {with_line(base_lines(), 7, "  trails_per_mode: 2"), ":7: calibration.trails_per_mode:", "unknown key"},
      {with_line(base_lines(), 8, "  estimate_from_trial: 3"), ":8: calibration.estimate_from_trial:", "[1, 2]"},
      {with_line(base_lines(), 12, "  levels: [0, 9]"), ":12: validation.levels:", "level 9 is not in 0..5"},
      {with_line(base_lines(), 12, "  levels: [2, 2]"), ":12: validation.levels:", "given twice"},
      {with_line(base_lines(), 12, "  levels: some"), ":12: validation.levels:", "`all`"},
      {with_line(base_lines(), 10, "  planner: greedy"), ":10: validation.planner:", "vap+ or vap"},
      {with_line(base_lines(), 5, "subjects: {count: many}"), ":5: subjects.count:", "expected an integer"},
      {with_line(base_lines(), 5, "subjects: {count: 0}"), ":5: subjects.count:", "must be in"},
      {with_line(base_lines(), 11, "  trials_per_level: 2.5"), ":11: validation.trials_per_level:", "2.5"},
      {with_line(base_lines(), 2, "task: " + (fs::path("/nonexistent") / "t.yaml").string()),
       ":2: task:", "/nonexistent/t.yaml"},
      {no_task, ":1: task:", "missing"},
      {with_line(base_lines(), 5, "subjects: 3"), ":5: subjects:", "expected a map"},
  };
  for (const Case& c : cases) {
    const std::string message = error_of(c.lines);
    const std::string file = (dir / "protocol.yaml").string();
    EXPECT_EQ(message.rfind(file + c.where, 0), 0u) << "expected " << file << c.where << ", got: " << message;
    EXPECT_NE(message.find(c.what), std::string::npos) << message;
  }
}

TEST_F(ProtocolFile, SyntaxErrorsAndMissingFilesNameTheFile) {
  const std::string file = (dir / "protocol.yaml").string();
  const std::string syntax = error_of(with_line(base_lines(), 11, "  trials_per_level: [3"));
  EXPECT_EQ(syntax.rfind(file + ":", 0), 0u) << syntax;
  EXPECT_NE(syntax.find("(yaml)"), std::string::npos) << syntax;

  const std::string missing = (dir / "absent.yaml").string();
  try {
    load_protocol(missing);
    FAIL() << "loaded a missing file";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(missing + ":0: ", 0), 0u) << e.what();
  }
}

// The profile is checked too: an unknown name fails at its line.
TEST_F(ProtocolFile, UnknownProfileFailsAtItsLine) {
  const std::string message = error_of(with_line(base_lines(), 3, "profile: foggy-swamp"));
  const std::string file = (dir / "protocol.yaml").string();
  EXPECT_EQ(message.rfind(file + ":3: profile:", 0), 0u) << message;
  EXPECT_NE(message.find("foggy-swamp"), std::string::npos) << message;
}

TEST_F(ProtocolFile, PerNodeIsABooleanDefaultingToFalse) {
  EXPECT_FALSE(load_protocol(write(base_lines())).calibration.per_node);  // the thesis's one p per module
  std::vector<std::string> lines = base_lines();
  lines.insert(lines.begin() + 8, "  per_node: true");  // line 9, in calibration
  EXPECT_TRUE(load_protocol(write(lines)).calibration.per_node);
  const std::string file = (dir / "protocol.yaml").string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"  per_node: sometimes", "'sometimes'"}, {"  per_node: 1.5", "'1.5'"}, {"  per_node: [true]", "a list"},
      {"  per_node: {a: 1}", "a map"},          {"  per_node:", "no value"},  {"  per_node: ~", "no value"}};
  for (const auto& [line, shown] : bad) {
    lines[8] = line;
    const std::string message = error_of(lines);
    EXPECT_EQ(message, file + ":9: calibration.per_node: expected true or false, got " + shown) << message;
  }
  lines[8] = "  per_node: true";
  lines[6] = "  trials_per_mode:";  // a number without a value
  EXPECT_EQ(error_of(lines), file + ":7: calibration.trials_per_mode: expected an integer, got no value");
}

TEST_F(ProtocolFile, RestartSceneIsSameOrNewDefaultingToSame) {
  using vap::study::RestartScene;
  EXPECT_EQ(load_protocol(write(base_lines())).restart_scene, RestartScene::Same);
  std::vector<std::string> lines = base_lines();
  lines.push_back("restart_scene: new");  // line 13
  EXPECT_EQ(load_protocol(write(lines)).restart_scene, RestartScene::New);
  lines.back() = "restart_scene: same";
  EXPECT_EQ(load_protocol(write(lines)).restart_scene, RestartScene::Same);
  const std::string file = (dir / "protocol.yaml").string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"restart_scene: shuffled", "'shuffled'"}, {"restart_scene: [new]", "a list"}, {"restart_scene:", "no value"}};
  for (const auto& [line, shown] : bad) {
    lines.back() = line;
    EXPECT_EQ(error_of(lines), file + ":13: restart_scene: expected same or new, got " + shown);
  }
}
