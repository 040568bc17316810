// The study's writers: study.json (vap-study/1), report.md and the cost
// curves, from a StudyResult built by hand.
#include "study/report.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <QApplication>
#include <QColor>
#include <QImage>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using vap::study::AssumptionFinding;
using vap::study::LevelResult;
using vap::study::StudyResult;
using Json = nlohmann::ordered_json;

// Qt Charts draws through Qt Widgets: one QApplication for the whole test
// binary, on the offscreen platform unless the environment chose one.
class QtEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    if (QCoreApplication::instance()) return;
    if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) qputenv("QT_QPA_PLATFORM", "offscreen");
    app_ = std::make_unique<QApplication>(argc_, argv_);
  }
  void TearDown() override { app_.reset(); }

 private:
  int argc_ = 1;
  char name_[16] = "study_tests";
  char* argv_[2] = {name_, nullptr};
  std::unique_ptr<QApplication> app_;
};

[[maybe_unused]] ::testing::Environment* const qt_environment = ::testing::AddGlobalTestEnvironment(new QtEnvironment);

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

LevelResult level(int n, std::vector<std::string> autonomous, double predicted, double p_low, double p_high, int trials,
                  int successes, double measured, double m_low, double m_high, double error) {
  LevelResult l;
  l.level = n;
  l.autonomous = std::move(autonomous);
  l.predicted = predicted;
  l.predicted_ci = {p_low, p_high};
  l.trials = trials;
  l.successes = successes;
  l.measured_mean = measured;
  l.measured_ci = {m_low, m_high};
  l.error_pct = error;
  return l;
}

struct ReportTest : ::testing::Test {
  fs::path dir;

  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir =
        fs::temp_directory_path() / ("vap-report-test-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  // Three levels: the optimum at 1 both ways; level 2 has no trials.
  StudyResult sample() const {
    StudyResult r;
    r.task = "bin-picking-uncluttered";
    r.protocol = "resources/studies/bin-picking-uncluttered.yaml";
    r.profile = "uncluttered";
    r.restart_scene = "new";
    r.mode = "fast";
    r.seed = 7;
    r.quick = true;
    r.estimated_task = (dir / "estimated-task.yaml").string();  // absolute: written relative
    r.calibration_sessions = {"calibration/s01", (dir / "calibration" / "s02").string()};
    r.calibration_trials = 12;
    r.validation_sessions = {"validation/s01"};
    r.levels = {level(0, {}, 33.1, 30.2, 36.4, 10, 9, 34.0, 31.0, 37.1, 2.6),
                level(1, {"object_selection"}, 20.5, 18.25, 23.0, 8, 8, 19.5, 17.0, 22.0, -5.1),
                level(2, {"object_selection", "xy_positioning"}, 25.0, 22.0, 28.0, 0, 0, kNan, kNan, kNan, kNan)};
    r.predicted_optimum = 1;
    r.measured_optimum = 1;
    r.mean_abs_error_pct = 3.86;
    r.sampling_error_pct = 12.34;
    r.trials_for_10pct = 14;
    r.predictions_inside_measured_ci = 1;
    AssumptionFinding fisher;
    fisher.module = "grasp_lift (manual)";
    fisher.test = "mode-context (Fisher)";
    fisher.p_value = 0.0123;
    fisher.violated = true;
    fisher.detail = "success 9/10 after manual height, 2/10 after autonomous";
    AssumptionFinding failure;
    failure.module = "height (autonomous)";
    failure.test = "failure model";
    failure.violated = false;
    failure.testable = false;
    failure.detail = "no trials";
    r.assumptions = {fisher, failure};
    r.elapsed_s = 61.5;
    r.simulated_s = 930.25;
    return r;
  }

  static Json read_json(const fs::path& path) {
    std::ifstream in(path);
    return Json::parse(in);
  }
  static std::string read_text(const fs::path& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
};

std::vector<std::string> keys(const Json& object) {
  std::vector<std::string> out;
  for (auto it = object.begin(); it != object.end(); ++it) out.push_back(it.key());
  return out;
}

TEST_F(ReportTest, StudyJsonHasTheExampleKeysInOrderThenTheRest) {
  vap::study::write_study_json(sample(), (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  const std::vector<std::string> expected{"format",
                                          "task",
                                          "mode",
                                          "seed",
                                          "estimated_task",
                                          "calibration",
                                          "levels",
                                          "predicted_optimum",
                                          "measured_optimum",
                                          "mean_abs_error_pct",
                                          "sampling_error_pct",
                                          "trials_for_10pct",
                                          "predictions_inside_measured_ci",
                                          "protocol",
                                          "profile",
                                          "restart_scene",
                                          "quick",
                                          "validation",
                                          "assumptions",
                                          "estimation_warnings",
                                          "complete",
                                          "stopped",
                                          "elapsed_s",
                                          "simulated_s"};
  EXPECT_EQ(keys(j), expected);
  EXPECT_EQ(keys(j["calibration"]), (std::vector<std::string>{"sessions", "trials", "mixed"}));
  EXPECT_EQ(keys(j["levels"][0]),
            (std::vector<std::string>{"level", "autonomous", "predicted", "predicted_ci", "trials", "measured_mean",
                                      "measured_ci", "error_pct", "successes", "measured_sd"}));
}

TEST_F(ReportTest, StudyJsonCarriesEveryFieldWithRelativePaths) {
  vap::study::write_study_json(sample(), (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  EXPECT_EQ(j["format"], "vap-study/1");
  EXPECT_EQ(j["task"], "bin-picking-uncluttered");
  EXPECT_EQ(j["mode"], "fast");
  EXPECT_EQ(j["seed"], 7);
  EXPECT_EQ(j["estimated_task"], "estimated-task.yaml");
  EXPECT_EQ(j["calibration"]["sessions"], Json::array({"calibration/s01", "calibration/s02"}));
  EXPECT_EQ(j["calibration"]["trials"], 12);
  ASSERT_EQ(j["levels"].size(), 3u);
  const Json& l0 = j["levels"][0];
  EXPECT_EQ(l0["level"], 0);
  EXPECT_EQ(l0["autonomous"], Json::array());
  EXPECT_DOUBLE_EQ(l0["predicted"].get<double>(), 33.1);
  EXPECT_EQ(l0["predicted_ci"], Json::array({30.2, 36.4}));
  EXPECT_EQ(l0["trials"], 10);
  EXPECT_EQ(l0["successes"], 9);
  EXPECT_DOUBLE_EQ(l0["measured_mean"].get<double>(), 34.0);
  EXPECT_EQ(l0["measured_ci"], Json::array({31.0, 37.1}));
  EXPECT_DOUBLE_EQ(l0["error_pct"].get<double>(), 2.6);
  EXPECT_EQ(j["levels"][1]["autonomous"], Json::array({"object_selection"}));
  EXPECT_DOUBLE_EQ(j["levels"][1]["predicted_ci"][0].get<double>(), 18.25);
  EXPECT_EQ(j["predicted_optimum"], 1);
  EXPECT_EQ(j["measured_optimum"], 1);
  EXPECT_DOUBLE_EQ(j["mean_abs_error_pct"].get<double>(), 3.86);
  EXPECT_DOUBLE_EQ(j["sampling_error_pct"].get<double>(), 12.34);
  EXPECT_EQ(j["trials_for_10pct"], 14);
  EXPECT_EQ(j["predictions_inside_measured_ci"], 1);
  EXPECT_EQ(j["protocol"], "resources/studies/bin-picking-uncluttered.yaml");
  EXPECT_EQ(j["profile"], "uncluttered");
  EXPECT_EQ(j["restart_scene"], "new");
  EXPECT_EQ(j["quick"], true);
  EXPECT_EQ(j["validation"]["sessions"], Json::array({"validation/s01"}));
  EXPECT_EQ(j["validation"]["trials"], 18);  // 10 + 8 + 0
  ASSERT_EQ(j["assumptions"].size(), 2u);
  EXPECT_EQ(j["assumptions"][0]["module"], "grasp_lift (manual)");
  EXPECT_EQ(j["assumptions"][0]["test"], "mode-context (Fisher)");
  EXPECT_DOUBLE_EQ(j["assumptions"][0]["p_value"].get<double>(), 0.0123);
  EXPECT_EQ(j["assumptions"][0]["violated"], true);
  EXPECT_EQ(j["assumptions"][0]["detail"], "success 9/10 after manual height, 2/10 after autonomous");
  EXPECT_EQ(j["assumptions"][0]["testable"], true);
  EXPECT_EQ(j["assumptions"][1]["violated"], false);
  EXPECT_EQ(j["assumptions"][1]["testable"], false);
  EXPECT_DOUBLE_EQ(j["assumptions"][1]["p_value"].get<double>(), 1.0);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["stopped"], "");
  EXPECT_DOUBLE_EQ(j["elapsed_s"].get<double>(), 61.5);
  EXPECT_DOUBLE_EQ(j["simulated_s"].get<double>(), 930.25);
}

TEST_F(ReportTest, StudyJsonPathsOutsideTheFolderStepUp) {
  StudyResult r = sample();
  r.validation_sessions = {(dir.parent_path() / "elsewhere" / "v01").string(), "./validation/../validation/s02"};
  vap::study::write_study_json(r, (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  EXPECT_EQ(j["validation"]["sessions"], Json::array({"../elsewhere/v01", "validation/s02"}));
}

TEST_F(ReportTest, StudyJsonWritesWhatDidNotRunAsNull) {
  StudyResult r = sample();
  r.measured_optimum = -1;
  vap::study::write_study_json(r, (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  const Json& l2 = j["levels"][2];
  EXPECT_EQ(l2["trials"], 0);
  EXPECT_TRUE(l2["measured_mean"].is_null());
  EXPECT_EQ(l2["measured_ci"], Json::array({nullptr, nullptr}));
  EXPECT_TRUE(l2["error_pct"].is_null());
  EXPECT_DOUBLE_EQ(l2["predicted"].get<double>(), 25.0);
  EXPECT_TRUE(j["measured_optimum"].is_null());
}

// The runner leaves a level it did not run at the struct's defaults (0).
TEST_F(ReportTest, LevelWithoutTrialsHasNoMeasurementEvenIfItsFieldsAreZero) {
  StudyResult r = sample();
  for (auto& l : r.levels) {
    l.trials = 0;
    l.measured_mean = 0.0;
    l.measured_ci = {0.0, 0.0};
    l.error_pct = 0.0;
  }
  r.mean_abs_error_pct = 0.0;
  vap::study::write_study_json(r, (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  EXPECT_TRUE(j["levels"][0]["measured_mean"].is_null());
  EXPECT_EQ(j["levels"][0]["measured_ci"], Json::array({nullptr, nullptr}));
  EXPECT_TRUE(j["levels"][0]["error_pct"].is_null());
  EXPECT_TRUE(j["mean_abs_error_pct"].is_null());
  vap::study::write_report_md(r, (dir / "report.md").string());
  const std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("| 0 | all manual | 33.1 [30.2, 36.4] | not run | 0 | 9 | - |\n"), std::string::npos) << md;
  EXPECT_NE(md.find("Average absolute error: - (no level was measured)"), std::string::npos) << md;
}

TEST_F(ReportTest, ReportMdHasOneTableRowPerLevel) {
  vap::study::write_report_md(sample(), (dir / "report.md").string());
  const std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("| Level | Plan (autonomous subtasks) | Predicted (s) [95% CI] | Measured mean (s) [95% CI] "
                    "| Trials | Successes | Error % |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 0 | all manual | 33.1 [30.2, 36.4] | 34.0 [31.0, 37.1] | 10 | 9 | +2.6 |\n"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| 1 | object_selection | 20.5 [18.2, 23.0] | 19.5 [17.0, 22.0] | 8 | 8 | -5.1 |\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 2 | object_selection, xy_positioning | 25.0 [22.0, 28.0] | not run | 0 | 0 | - |\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("Average absolute error: 3.9%"), std::string::npos) << md;
  EXPECT_NE(md.find("exact predictions would still be off by 12.3% on average"), std::string::npos) << md;
  EXPECT_NE(md.find("about 14 trials per level would bring that to 10%"), std::string::npos) << md;
  EXPECT_NE(md.find("Predictions inside the measured mean's 95% interval: 1 of 2."), std::string::npos) << md;
}

TEST_F(ReportTest, ReportMdStatesModeOptimaAndAssumptions) {
  vap::study::write_report_md(sample(), (dir / "report.md").string());
  const std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("- Mode: fast (lockstep in one process, no ROS)"), std::string::npos) << md;
  EXPECT_NE(md.find("- Scene profile: uncluttered"), std::string::npos) << md;
  EXPECT_NE(md.find("- After a hard fault: the scene laid out again (restart_scene: new)"), std::string::npos) << md;
  EXPECT_NE(md.find("- Predicted optimum: level 1 (20.5 s)"), std::string::npos) << md;
  EXPECT_NE(md.find("- Measured optimum: level 1 (19.5 s)"), std::string::npos) << md;
  EXPECT_NE(md.find("The measured optimum is the predicted one."), std::string::npos) << md;
  EXPECT_NE(md.find("| grasp_lift (manual) | mode-context (Fisher) | 0.012 | **violated** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| height (autonomous) | failure model | 1.000 | not testable | no trials |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("Modules that break the model's assumptions: grasp_lift (manual)."), std::string::npos) << md;
  EXPECT_EQ(md.find("Incomplete"), std::string::npos) << md;
}

TEST_F(ReportTest, EstimationWarningsAreListedOnlyWhenThereAreAny) {
  vap::study::write_report_md(sample(), (dir / "report.md").string());
  EXPECT_EQ(read_text(dir / "report.md").find("Estimation warnings"), std::string::npos);
  StudyResult r = sample();
  r.estimation_warnings = {"group 1 of node 'n_x' (line 9) gives its own edge p"};
  vap::study::write_report_md(r, (dir / "report.md").string());
  EXPECT_NE(read_text(dir / "report.md").find("## Estimation warnings\n\n- group 1 of node 'n_x' (line 9) gives"),
            std::string::npos);
  vap::study::write_study_json(r, (dir / "study.json").string());
  EXPECT_EQ(read_json(dir / "study.json")["estimation_warnings"], Json::array({r.estimation_warnings[0]}));
}

TEST_F(ReportTest, ReportMdTellsWhetherDifferentOptimaAreWithinTheInterval) {
  StudyResult r = sample();
  r.measured_optimum = 0;  // predicted 33.1, outside level 1's [18.25, 23.0]
  vap::study::write_report_md(r, (dir / "report.md").string());
  std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("predicted cost (33.1 s) is outside the predicted optimum's 95% interval [18.2, 23.0]"),
            std::string::npos)
      << md;
  r.levels[0].predicted = 22.5;
  vap::study::write_report_md(r, (dir / "report.md").string());
  md = read_text(dir / "report.md");
  EXPECT_NE(md.find("predicted cost (22.5 s) is inside"), std::string::npos) << md;
}

TEST_F(ReportTest, IncompleteStudySaysWhyAndWhatRan) {
  StudyResult r = sample();
  r.complete = false;
  r.stopped = "interrupted by SIGINT";
  r.mode = "ros";
  vap::study::write_report_md(r, (dir / "report.md").string());
  const std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("**Incomplete study**: stopped early (interrupted by SIGINT)"), std::string::npos) << md;
  EXPECT_NE(md.find("- Calibration: 12 trials in 2 sessions; estimated task: estimated-task.yaml\n"), std::string::npos)
      << md;
  EXPECT_NE(md.find("- Validation: 18 trials in 1 session\n"), std::string::npos) << md;
  EXPECT_NE(md.find("- Mode: ros ("), std::string::npos) << md;
  vap::study::write_study_json(r, (dir / "study.json").string());
  const Json j = read_json(dir / "study.json");
  EXPECT_EQ(j["complete"], false);
  EXPECT_EQ(j["stopped"], "interrupted by SIGINT");
  EXPECT_EQ(j["calibration"]["mixed"], Json::array());
}

// The protocol's mixed calibration plans, each as its autonomous subtasks.
TEST_F(ReportTest, MixedCalibrationPlansAreNamed) {
  StudyResult r = sample();
  r.calibration_mixed = {{"xy", "grasp"}, {"grasp"}};
  vap::study::write_report_md(r, (dir / "report.md").string());
  const std::string md = read_text(dir / "report.md");
  EXPECT_NE(md.find("- Calibration: 12 trials in 2 sessions (all manual, all autonomous and the mixed plans with "
                    "autonomous: xy, grasp; grasp); estimated task: estimated-task.yaml\n"),
            std::string::npos)
      << md;
  vap::study::write_study_json(r, (dir / "study.json").string());
  EXPECT_EQ(read_json(dir / "study.json")["calibration"]["mixed"], Json::parse(R"([["xy", "grasp"], ["grasp"]])"));
}

TEST_F(ReportTest, TableCellsEscapePipes) {
  StudyResult r = sample();
  r.assumptions[0].detail = "a|b";
  vap::study::write_report_md(r, (dir / "report.md").string());
  EXPECT_NE(read_text(dir / "report.md").find("| a\\|b |"), std::string::npos);
}

TEST_F(ReportTest, WritersNameThePathTheyCannotWrite) {
  const std::string bad = (dir / "missing" / "out").string();
  for (auto write : {vap::study::write_study_json, vap::study::write_report_md, vap::study::write_cost_curves_png}) {
    try {
      write(sample(), bad);
      ADD_FAILURE() << "no error for " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
}

// Columns of the picture holding at least one pixel of exactly this colour:
// a curve across the plot fills hundreds, a legend swatch a few dozen.
int columns_with(const QImage& image, unsigned rgb) {
  int columns = 0;
  for (int x = 0; x < image.width(); ++x) {
    for (int y = 0; y < image.height(); ++y) {
      if ((image.pixel(x, y) & 0xffffffu) == rgb) {
        ++columns;
        break;
      }
    }
  }
  return columns;
}

TEST_F(ReportTest, CostCurvesPngShowsBothCurves) {
  StudyResult r = sample();
  r.levels[2] = level(2, {"object_selection", "xy_positioning"}, 25.0, 22.0, 28.0, 5, 5, 26.0, 23.0, 29.0, 3.8);
  const fs::path png = dir / "cost-curves.png";
  vap::study::write_cost_curves_png(r, png.string());
  QImage image;
  ASSERT_TRUE(image.load(QString::fromStdString(png.string())));
  EXPECT_EQ(image.width(), vap::study::kCostCurvesWidth);
  EXPECT_EQ(image.height(), vap::study::kCostCurvesHeight);
  EXPECT_EQ(image.width(), 1000);
  EXPECT_EQ(image.height(), 600);
  EXPECT_GT(columns_with(image, vap::study::kPredictedRgb), 300);
  EXPECT_GT(columns_with(image, vap::study::kMeasuredRgb), 300);
}

TEST_F(ReportTest, CostCurvesPngDrawsNoMeasuredCurveWhenNothingWasMeasured) {
  StudyResult r = sample();
  for (auto& l : r.levels) l.trials = 0;
  r.measured_optimum = -1;
  const fs::path png = dir / "cost-curves.png";
  vap::study::write_cost_curves_png(r, png.string());
  QImage image;
  ASSERT_TRUE(image.load(QString::fromStdString(png.string())));
  EXPECT_GT(columns_with(image, vap::study::kPredictedRgb), 300);
  EXPECT_LT(columns_with(image, vap::study::kMeasuredRgb), 60);
}

}  // namespace
