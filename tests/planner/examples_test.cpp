// The bundled example tasks: they load, every plan of theirs is feasible, and
// the README's example output is what vap-plan prints today.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "planner/analysis.hpp"
#include "planner/report.hpp"
#include "planner/task_loader.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace vap::planner;
using vap::planner::testing::read_file;

namespace {

std::vector<fs::path> example_files() { return vap::planner::testing::yaml_files(VAP_TASKS_DIR); }

}  // namespace

TEST(Examples, TheSixThesisTasksAreBundled) {
  std::vector<std::string> names;
  for (const auto& f : example_files()) names.push_back(f.stem().string());
  for (const char* expected :
       {"bin-picking-uncluttered-trial2", "bin-picking-uncluttered-trial3", "bin-picking-cluttered-trial2",
        "bin-picking-cluttered-trial3", "disinfection-average", "disinfection-low-performer"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
}

TEST(Examples, EveryPlanOfEveryExampleIsFeasible) {
  for (const auto& file : example_files()) {
    SCOPED_TRACE(file.string());
    const Task task = load_task_file(file.string());
    const std::vector<int> switchable = task.switchable();
    ASSERT_GE(switchable.size(), 5u);
    Evaluator evaluator(task);
    for (std::uint64_t mask = 0; mask < (std::uint64_t{1} << switchable.size()); ++mask) {
      std::vector<int> autonomous;
      for (std::size_t b = 0; b < switchable.size(); ++b) {
        if (mask >> b & 1) autonomous.push_back(switchable[b]);
      }
      const double cost = evaluator.evaluate(plan_with_autonomous(task, autonomous));
      EXPECT_TRUE(std::isfinite(cost) && cost > 0.0) << "plan mask " << mask;
    }
  }
}

// The cluttered study's graph only adds who chose the object and who lowered
// the fingers: with one p per module, as both files give, every plan costs
// what it costs on the thesis's trial-3 graph.
TEST(Examples, TheClutteredStudyGraphCostsWhatTheTrial3GraphCosts) {
  const Task study = load_task_file((fs::path(VAP_TASKS_DIR) / "bin-picking-cluttered-study.yaml").string());
  const Task trial3 = load_task_file((fs::path(VAP_TASKS_DIR) / "bin-picking-cluttered-trial3.yaml").string());
  ASSERT_EQ(study.switchable(), trial3.switchable());
  EXPECT_EQ(study.nodes.size(), 19u);  // trial 3's 11, a copy of 5 for the other chooser, 4 grasp nodes for 1
  Evaluator on_study(study), on_trial3(trial3);
  const std::vector<int> switchable = study.switchable();
  for (std::uint64_t mask = 0; mask < (std::uint64_t{1} << switchable.size()); ++mask) {
    std::vector<int> autonomous;
    for (std::size_t b = 0; b < switchable.size(); ++b) {
      if (mask >> b & 1) autonomous.push_back(switchable[b]);
    }
    const double expected = on_trial3.evaluate(plan_with_autonomous(trial3, autonomous));
    EXPECT_NEAR(on_study.evaluate(plan_with_autonomous(study, autonomous)), expected, 1e-9 * expected) << mask;
  }
}

TEST(Examples, HeaderSaysTheGraphIsAReconstruction) {
  for (const auto& file : example_files()) {
    const std::string text = read_file(file);
    EXPECT_NE(text.find("not in its text"), std::string::npos) << file;
    EXPECT_NE(text.find("TABLE"), std::string::npos) << file << " cites no thesis table";
  }
}

// README shows `vap-plan FILE` output after a marker line
// <!-- vap-plan-output: FILE --> in a ```text block; it must stay true.
TEST(Examples, ReadmeExampleOutputIsCurrent) {
  const std::string readme = read_file(fs::path(VAP_TASKS_DIR) / ".." / ".." / "README.md");
  const std::string marker = "<!-- vap-plan-output: ";
  const auto at = readme.find(marker);
  ASSERT_NE(at, std::string::npos) << "README has no vap-plan example";
  const auto name_end = readme.find(" -->", at);
  const std::string file = readme.substr(at + marker.size(), name_end - at - marker.size());
  const auto block = readme.find("```text\n", name_end);
  ASSERT_NE(block, std::string::npos);
  const auto block_end = readme.find("```", block + 8);
  const std::string shown = readme.substr(block + 8, block_end - block - 8);

  const Task task = load_task_file((fs::path(VAP_TASKS_DIR) / ".." / ".." / file).string());
  std::ostringstream out;
  write_analysis_text(out, task, analyze(task, {}));
  EXPECT_EQ(shown, out.str()) << "update README.md with the output of vap-plan " << file;
}
