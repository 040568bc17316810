// The plan-choice logic, the autonomy panel and the plan view,
// rendered offscreen and driven with Qt Test's input functions.
#include <gtest/gtest.h>

#include <QAbstractAxis>
#include <QApplication>
#include <QChart>
#include <QChartView>
#include <QDir>
#include <QHeaderView>
#include <QLabel>
#include <QLineSeries>
#include <QListWidget>
#include <QRadioButton>
#include <QScatterSeries>
#include <QSignalSpy>
#include <QSlider>
#include <QSpinBox>
#include <QTableWidget>
#include <QTest>
#include <QValueAxis>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/analysis.hpp"
#include "planner/task_loader.hpp"
#include "ui/autonomy_panel.hpp"
#include "ui/plan_view.hpp"

namespace {

using vap::planner::Analysis;
using vap::planner::Mode;
using vap::planner::Plan;
using vap::planner::Task;
using vap::ui::AutonomyPanel;
using vap::ui::PlanChoice;
using vap::ui::PlanSource;
using vap::ui::PlanView;

std::string task_path(const std::string& name) { return std::string(VAP_TASKS_DIR) + "/" + name; }
Task load(const std::string& name) { return vap::planner::load_task_file(task_path(name)); }

Analysis analyze(const Task& task) {
  vap::planner::AnalysisOptions options;
  options.exact_limit = vap::ui::kPlanViewExactLimit;
  return vap::planner::analyze(task, options);
}

std::vector<std::string> bundled_tasks() {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(VAP_TASKS_DIR)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

QString screenshot_path(const QString& name) {
  const QString dir = QStringLiteral(VAP_UI_SCREENSHOT_DIR);
  QDir().mkpath(dir);
  return dir + QLatin1Char('/') + name;
}

std::vector<int> autonomous_of(const Plan& plan) {
  std::vector<int> out;
  for (int s = 0; s < static_cast<int>(plan.size()); ++s) {
    if (plan[s] == Mode::Autonomous) out.push_back(s);
  }
  return out;
}

// A task with a fixed subtask (only a manual module) between two switchable ones.
const char* kFixedTask = R"(format: vap-task/1
name: with-fixed
cost_unit: s
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 2}
    manual: {p: 0.8, cost: 3}
  - id: fixed
    name: Fixed step
    manual: {p: 1.0, cost: 1}
  - id: b
    autonomous: {p: 0.6, cost: 1}
    manual: {p: 0.95, cost: 4}
graph:
  start: S
  goal: G
  nodes:
    - {id: S, next: [{to: na}]}
    - {id: na, subtask: a, next: [{to: nf}], on_failure: {cost: 2, goto: S}}
    - {id: nf, subtask: fixed, next: [{to: nb}]}
    - {id: nb, subtask: b, next: [{to: G}], on_failure: {cost: 2, goto: S}}
    - {id: G}
)";

QLineSeries* line_series(QChart* chart, const QString& name) {
  for (QAbstractSeries* s : chart->series()) {
    if (s->name() == name) return qobject_cast<QLineSeries*>(s);
  }
  return nullptr;
}
QScatterSeries* scatter_series(QChart* chart, const QString& name) {
  for (QAbstractSeries* s : chart->series()) {
    if (s->name() == name) return qobject_cast<QScatterSeries*>(s);
  }
  return nullptr;
}

// ---- PlanChoice ----------------------------------------------------------------

TEST(PlanChoice, EveryBundledTaskEveryChoiceMatchesTheAnalysis) {
  const auto names = bundled_tasks();
  ASSERT_GE(names.size(), 6u);
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    const Task task = load(name);
    const Analysis a = analyze(task);
    const int k = static_cast<int>(a.switchable.size());
    ASSERT_EQ(static_cast<int>(a.vap_levels.size()), k + 1);
    for (int level = 0; level <= k; ++level) {
      SCOPED_TRACE(level);
      const Plan vap = vap::ui::plan_for(task, a, {PlanSource::kVapOperatorLevel, level});
      ASSERT_EQ(vap.size(), task.subtasks.size());
      EXPECT_EQ(autonomous_of(vap), a.vap_levels[level].autonomous);
      // VAP level k = the first k of the ranking, as a set.
      std::vector<int> prefix(a.vap_ranking.begin(), a.vap_ranking.begin() + level);
      std::sort(prefix.begin(), prefix.end());
      EXPECT_EQ(autonomous_of(vap), prefix);
      EXPECT_EQ(vap::ui::autonomy_level(a, {PlanSource::kVapOperatorLevel, level}), level);

      const Plan plus = vap::ui::plan_for(task, a, {PlanSource::kVapPlusChosenLevel, level});
      EXPECT_EQ(autonomous_of(plus), a.vap_plus.levels[level].autonomous);
      EXPECT_EQ(static_cast<int>(autonomous_of(plus).size()), level);
      const auto info = vap::ui::plan_info(a, {PlanSource::kVapPlusChosenLevel, level});
      EXPECT_EQ(info.level, level);
      EXPECT_EQ(info.planner, "vap+");
    }
    ASSERT_GE(a.vap_plus.optimal_level, 0);
    // The optimal choice ignores its level.
    const Plan best = vap::ui::plan_for(task, a, {PlanSource::kVapPlusOptimal, 12345});
    EXPECT_EQ(autonomous_of(best), a.vap_plus.levels[a.vap_plus.optimal_level].autonomous);
    EXPECT_EQ(vap::ui::autonomy_level(a, {PlanSource::kVapPlusOptimal, -7}), a.vap_plus.optimal_level);
    EXPECT_EQ(vap::ui::plan_info(a, {PlanSource::kVapOperatorLevel, 0}).planner, "vap");

    for (PlanSource source : {PlanSource::kVapOperatorLevel, PlanSource::kVapPlusChosenLevel}) {
      EXPECT_THROW(vap::ui::plan_for(task, a, {source, -1}), std::invalid_argument);
      EXPECT_THROW(vap::ui::plan_for(task, a, {source, k + 1}), std::invalid_argument);
      EXPECT_THROW(vap::ui::autonomy_level(a, {source, k + 1}), std::invalid_argument);
    }
  }
}

TEST(PlanChoice, FixedSubtasksKeepTheirOnlyMode) {
  const Task task = vap::planner::parse_task(kFixedTask, "with-fixed.yaml");
  const Analysis a = analyze(task);
  ASSERT_EQ(a.switchable.size(), 2u);
  for (int level = 0; level <= 2; ++level) {
    for (PlanSource source : {PlanSource::kVapOperatorLevel, PlanSource::kVapPlusChosenLevel}) {
      const Plan plan = vap::ui::plan_for(task, a, {source, level});
      EXPECT_EQ(plan[1], Mode::Manual);
    }
  }
  // Ranking by autonomous p: a (0.9) before b (0.6).
  EXPECT_EQ(vap::ui::plan_for(task, a, {PlanSource::kVapOperatorLevel, 1}),
            (Plan{Mode::Autonomous, Mode::Manual, Mode::Manual}));
}

TEST(PlanChoice, NoOptimumAndForeignAnalysisThrow) {
  const Task task = load("bin-picking-uncluttered-trial2.yaml");
  Analysis a = analyze(task);
  a.vap_plus.optimal_level = -1;  // as when every level is infeasible
  EXPECT_THROW(vap::ui::plan_for(task, a, {PlanSource::kVapPlusOptimal, 0}), std::invalid_argument);
  // An analysis of another task (7 switchable subtasks) does not fit this one (5).
  const Analysis other = analyze(load("disinfection-average.yaml"));
  EXPECT_THROW(vap::ui::plan_for(task, other, {PlanSource::kVapPlusChosenLevel, 1}), std::invalid_argument);
}

TEST(PlanChoice, NamesAndEquality) {
  EXPECT_STREQ(vap::ui::planner_name(PlanSource::kVapOperatorLevel), "vap");
  EXPECT_STREQ(vap::ui::planner_name(PlanSource::kVapPlusOptimal), "vap+");
  EXPECT_STREQ(vap::ui::planner_name(PlanSource::kVapPlusChosenLevel), "vap+");
  EXPECT_EQ(vap::ui::source_label(PlanSource::kVapOperatorLevel), QString("VAP: operator's level"));
  EXPECT_EQ(vap::ui::source_label(PlanSource::kVapPlusOptimal), QString("VAP+: optimal level"));
  EXPECT_EQ(vap::ui::source_label(PlanSource::kVapPlusChosenLevel), QString("VAP+: chosen level"));
  EXPECT_TRUE((PlanChoice{PlanSource::kVapPlusOptimal, 1} == PlanChoice{PlanSource::kVapPlusOptimal, 3}));
  EXPECT_FALSE((PlanChoice{PlanSource::kVapPlusChosenLevel, 1} == PlanChoice{PlanSource::kVapPlusChosenLevel, 3}));
  EXPECT_FALSE((PlanChoice{PlanSource::kVapOperatorLevel, 1} == PlanChoice{PlanSource::kVapPlusChosenLevel, 1}));
  EXPECT_EQ(vap::ui::cost_text(38.2149), QString("38.21"));
  EXPECT_EQ(vap::ui::cost_text(vap::planner::kInfeasible), QString("infeasible"));
  EXPECT_EQ(vap::ui::cost_with_unit(38.2149, "s"), QString("38.21 s"));
  EXPECT_EQ(vap::ui::cost_with_unit(vap::planner::kInfeasible, "s"), QString("infeasible"));
}

// ---- AutonomyPanel ------------------------------------------------------------------

struct AutonomyPanelTest : ::testing::Test {
  Task task = load("bin-picking-uncluttered-trial2.yaml");
  Analysis analysis = analyze(task);
  AutonomyPanel panel;

  void SetUp() override {
    panel.resize(900, 500);
    panel.set_task(task, analysis);
    panel.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&panel));
  }
  QString expected_cost(int level) const {
    return "E = " + vap::ui::cost_with_unit(analysis.vap_levels[level].expected_cost, task.cost_unit);
  }
};

TEST_F(AutonomyPanelTest, ShowsLevelsRankingAndCost) {
  const int k = static_cast<int>(analysis.switchable.size());
  EXPECT_EQ(panel.max_level(), k);
  EXPECT_EQ(panel.slider()->minimum(), 0);
  EXPECT_EQ(panel.slider()->maximum(), k);
  EXPECT_NE(panel.slider()->tickPosition(), QSlider::NoTicks);
  EXPECT_EQ(panel.level(), 0);
  EXPECT_EQ(panel.level_label(0), QString("0: all manual"));
  // Ranking of this task: height, yaw, grasp, xy, select (vap-plan).
  EXPECT_EQ(panel.level_label(1), QString("1: + Height (P4) (p=0.90)"));
  EXPECT_EQ(panel.level_label(k), QString("5: all autonomous (+ Object selection (P3), p=0.70)"));
  ASSERT_EQ(panel.level_list()->count(), k + 1);
  for (int l = 0; l <= k; ++l) EXPECT_EQ(panel.level_list()->item(l)->text(), panel.level_label(l));
  EXPECT_EQ(panel.emphasised_level(), 0);
  EXPECT_TRUE(panel.level_list()->item(0)->font().bold());
  EXPECT_FALSE(panel.level_list()->item(1)->font().bold());

  ASSERT_EQ(panel.ranking_table()->rowCount(), k);
  for (int r = 0; r < k; ++r) {
    const auto& s = task.subtasks[analysis.vap_ranking[r]];
    EXPECT_EQ(panel.ranking_table()->item(r, 0)->text(), QString::number(r + 1));
    EXPECT_EQ(panel.ranking_table()->item(r, 1)->text(), QString::fromStdString(s.name));
    EXPECT_EQ(panel.ranking_table()->item(r, 2)->text(), QString::number(s.modules[0]->p, 'f', 2));
    EXPECT_EQ(panel.ranking_table()->item(r, 3)->text(), QString::number(s.modules[1]->p, 'f', 2));
    EXPECT_EQ(panel.ranking_table()->item(r, 4)->text(), QString("M"));
  }
  EXPECT_EQ(panel.level_text(), QString("Level 0 of 5"));
  EXPECT_EQ(panel.expected_cost_text(), expected_cost(0));
  EXPECT_EQ(panel.expected_cost_text(), QString("E = 64.18 s"));  // vap-plan: VAP level 0
  EXPECT_TRUE(panel.findChild<QLabel*>("levelNote")->text().contains("next subtask boundary"));
}

TEST_F(AutonomyPanelTest, KeyboardMovesTheSliderAndEmits) {
  QSignalSpy spy(&panel, &AutonomyPanel::level_changed);
  panel.slider()->setFocus();
  EXPECT_EQ(panel.slider()->focusPolicy() & Qt::TabFocus, Qt::TabFocus);
  QTest::keyClick(panel.slider(), Qt::Key_Right);
  ASSERT_EQ(spy.count(), 1);
  EXPECT_EQ(spy.at(0).at(0).toInt(), 1);
  EXPECT_EQ(panel.level(), 1);
  EXPECT_EQ(panel.level_text(), QString("Level 1 of 5"));
  EXPECT_EQ(panel.expected_cost_text(), expected_cost(1));
  EXPECT_EQ(panel.emphasised_level(), 1);
  EXPECT_TRUE(panel.level_list()->item(1)->font().bold());
  EXPECT_FALSE(panel.level_list()->item(0)->font().bold());
  EXPECT_EQ(panel.ranking_table()->item(0, 4)->text(), QString("A"));
  EXPECT_EQ(panel.ranking_table()->item(1, 4)->text(), QString("M"));

  QTest::keyClick(panel.slider(), Qt::Key_PageUp);
  QTest::keyClick(panel.slider(), Qt::Key_Right);
  QTest::keyClick(panel.slider(), Qt::Key_Right);
  EXPECT_EQ(panel.level(), 4);
  EXPECT_EQ(spy.count(), 4);
  EXPECT_EQ(spy.last().at(0).toInt(), 4);
  EXPECT_EQ(panel.expected_cost_text(), QString("E = 38.21 s"));
  for (int r = 0; r < 5; ++r) EXPECT_EQ(panel.ranking_table()->item(r, 4)->text(), QString(r < 4 ? "A" : "M"));

  QTest::keyClick(panel.slider(), Qt::Key_End);
  EXPECT_EQ(panel.level(), 5);
  QTest::keyClick(panel.slider(), Qt::Key_Right);  // already at K: no change, no signal
  EXPECT_EQ(panel.level(), 5);
  EXPECT_EQ(spy.count(), 5);
  QTest::keyClick(panel.slider(), Qt::Key_Left);
  EXPECT_EQ(panel.level(), 4);
  EXPECT_EQ(spy.last().at(0).toInt(), 4);
}

TEST_F(AutonomyPanelTest, SetLevelClampsAndNewTaskKeepsOrClampsTheLevel) {
  QSignalSpy spy(&panel, &AutonomyPanel::level_changed);
  panel.set_level(99);
  EXPECT_EQ(panel.level(), 5);
  ASSERT_EQ(spy.count(), 1);
  EXPECT_EQ(spy.at(0).at(0).toInt(), 5);
  panel.set_level(5);  // unchanged: no signal
  EXPECT_EQ(spy.count(), 1);

  const Task disinfection = load("disinfection-average.yaml");
  const Analysis da = analyze(disinfection);
  panel.set_task(disinfection, da);
  EXPECT_EQ(panel.level(), 5);
  EXPECT_EQ(spy.count(), 1);
  EXPECT_EQ(panel.slider()->maximum(), 7);
  EXPECT_EQ(panel.ranking_table()->rowCount(), 7);
  EXPECT_EQ(panel.level_list()->count(), 8);
  panel.set_level(7);
  EXPECT_EQ(spy.count(), 2);

  panel.set_task(task, analysis);  // K = 5 again: 7 is clamped to 5
  EXPECT_EQ(panel.level(), 5);
  ASSERT_EQ(spy.count(), 3);
  EXPECT_EQ(spy.last().at(0).toInt(), 5);
  EXPECT_EQ(panel.expected_cost_text(), expected_cost(5));
}

TEST_F(AutonomyPanelTest, InfeasibleLevelSaysSo) {
  Analysis broken = analysis;
  broken.vap_levels[2].expected_cost = vap::planner::kInfeasible;
  panel.set_task(task, broken);
  panel.set_level(2);
  EXPECT_EQ(panel.expected_cost_text(), QString("E = infeasible"));
}

TEST_F(AutonomyPanelTest, ClickingALevelSelectsIt) {
  QSignalSpy spy(&panel, &AutonomyPanel::level_changed);
  QListWidget* list = panel.level_list();
  const QRect rect = list->visualItemRect(list->item(3));
  QTest::mouseClick(list->viewport(), Qt::LeftButton, Qt::NoModifier, rect.center());
  EXPECT_EQ(panel.level(), 3);
  ASSERT_EQ(spy.count(), 1);
  EXPECT_EQ(spy.at(0).at(0).toInt(), 3);
}

TEST_F(AutonomyPanelTest, Screenshot) {
  panel.set_level(3);
  QApplication::processEvents();
  EXPECT_TRUE(panel.grab().save(screenshot_path("autonomy_panel.png")));
  const Task disinfection = load("disinfection-average.yaml");
  panel.set_task(disinfection, analyze(disinfection));
  panel.set_level(5);
  QApplication::processEvents();
  EXPECT_TRUE(panel.grab().save(screenshot_path("autonomy_panel_disinfection.png")));
}

// ---- PlanView ---------------------------------------------------------------------------

struct PlanViewTest : ::testing::Test {
  Task task = load("bin-picking-uncluttered-trial2.yaml");
  PlanView view;

  void SetUp() override {
    view.resize(900, 500);
    view.set_task(task);
    view.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&view));
  }
};

TEST_F(PlanViewTest, TableShowsTheLevelsAndTheOptimum) {
  const Analysis& a = view.analysis();
  const Analysis expected = analyze(task);
  ASSERT_EQ(a.vap_plus.optimal_level, expected.vap_plus.optimal_level);
  EXPECT_EQ(a.vap_plus.optimal_level, 4);  // vap-plan: optimal level 4 of 5
  EXPECT_EQ(view.task().name, task.name);
  const int k = static_cast<int>(a.switchable.size());
  const int rows = static_cast<int>(task.subtasks.size());
  QTableWidget* table = view.level_table();
  ASSERT_EQ(table->columnCount(), k + 1);
  ASSERT_EQ(table->rowCount(), rows + 1);
  EXPECT_EQ(view.highlighted_level(), a.vap_plus.optimal_level);
  for (int c = 0; c <= k; ++c) {
    const QString header = table->horizontalHeaderItem(c)->text();
    EXPECT_EQ(header, c == a.vap_plus.optimal_level ? QString("%1 *").arg(c) : QString::number(c));
  }
  const QColor optimal_background = table->item(rows, a.vap_plus.optimal_level)->background().color();
  for (int c = 0; c <= k; ++c) {
    EXPECT_EQ(table->item(rows, c)->background().color() == optimal_background, c == a.vap_plus.optimal_level);
  }
  // The cost row as vap-plan prints it.
  const char* costs[] = {"64.18", "53.17", "45.57", "41.45", "38.21", "45.14"};
  EXPECT_EQ(table->verticalHeaderItem(rows)->text(), QString("Expected cost"));
  for (int c = 0; c <= k; ++c) {
    EXPECT_EQ(table->item(rows, c)->text(), vap::ui::cost_text(a.vap_plus.levels[c].expected_cost));
    EXPECT_EQ(table->item(rows, c)->text(), QString(costs[c]));
  }
  // A/M cells equal each level's autonomous set; A cells look different from M cells.
  for (int s = 0; s < rows; ++s) {
    EXPECT_EQ(table->verticalHeaderItem(s)->text(), QString::fromStdString(task.subtasks[s].name));
    for (int c = 0; c <= k; ++c) {
      const auto& aut = a.vap_plus.levels[c].autonomous;
      const bool autonomous = std::find(aut.begin(), aut.end(), s) != aut.end();
      EXPECT_EQ(table->item(s, c)->text(), QString(autonomous ? "A" : "M")) << s << " " << c;
    }
  }
  EXPECT_NE(table->item(0, 0)->background().color(), table->item(0, 1)->background().color());  // xy: M then A
}

TEST_F(PlanViewTest, ChartHasBothCurvesAndBothOptima) {
  const Analysis& a = view.analysis();
  QChart* chart = view.chart_view()->chart();
  QLineSeries* vap = line_series(chart, "VAP");
  QLineSeries* plus = line_series(chart, "VAP+");
  ASSERT_NE(vap, nullptr);
  ASSERT_NE(plus, nullptr);
  ASSERT_EQ(vap->count(), static_cast<int>(a.vap_levels.size()));
  ASSERT_EQ(plus->count(), static_cast<int>(a.vap_plus.levels.size()));
  for (int l = 0; l < vap->count(); ++l) {
    EXPECT_DOUBLE_EQ(vap->at(l).x(), l);
    EXPECT_DOUBLE_EQ(vap->at(l).y(), a.vap_levels[l].expected_cost);
    EXPECT_DOUBLE_EQ(plus->at(l).x(), l);
    EXPECT_DOUBLE_EQ(plus->at(l).y(), a.vap_plus.levels[l].expected_cost);
  }
  QScatterSeries* optimum = scatter_series(chart, "VAP+ optimum");
  ASSERT_NE(optimum, nullptr);
  ASSERT_EQ(optimum->count(), 1);
  EXPECT_DOUBLE_EQ(optimum->at(0).x(), a.vap_plus.optimal_level);
  EXPECT_DOUBLE_EQ(optimum->at(0).y(), a.vap_plus.levels[a.vap_plus.optimal_level].expected_cost);
  ASSERT_TRUE(a.exact.has_value());
  QScatterSeries* exact = scatter_series(chart, "Exact optimum");
  ASSERT_NE(exact, nullptr);
  ASSERT_EQ(exact->count(), 1);
  EXPECT_DOUBLE_EQ(exact->at(0).x(), static_cast<double>(a.exact->autonomous.size()));
  EXPECT_DOUBLE_EQ(exact->at(0).y(), a.exact->expected_cost);
  EXPECT_NE(exact->markerShape(), optimum->markerShape());
  // Integer level ticks 0..K.
  const auto axes = chart->axes(Qt::Horizontal);
  ASSERT_EQ(axes.size(), 1);
  auto* x = qobject_cast<QValueAxis*>(axes[0]);
  ASSERT_NE(x, nullptr);
  EXPECT_DOUBLE_EQ(x->min(), 0.0);
  EXPECT_DOUBLE_EQ(x->max(), 5.0);
  EXPECT_EQ(x->tickCount(), 6);
  EXPECT_EQ(x->labelFormat(), QString("%d"));
}

TEST_F(PlanViewTest, InfeasibleLevelsAreLeftOutWithANote) {
  // Manual b can never succeed and autonomous b can: every level without b
  // autonomous is infeasible (a failure loop that never exits).
  const char* text = R"(format: vap-task/1
name: partly-infeasible
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 2}
    manual: {p: 0.8, cost: 1}
  - id: b
    autonomous: {p: 0.5, cost: 1}
    manual: {p: 0.0, cost: 4}
graph:
  start: S
  goal: G
  nodes:
    - {id: S, next: [{to: na}]}
    - {id: na, subtask: a, next: [{to: nb}], on_failure: {goto: S}}
    - {id: nb, subtask: b, next: [{to: G}], on_failure: {goto: S}}
    - {id: G}
)";
  view.set_task(vap::planner::parse_task(text, "partly.yaml"));
  const Analysis& a = view.analysis();
  int vap_feasible = 0, plus_feasible = 0;
  for (const auto& l : a.vap_levels) vap_feasible += std::isfinite(l.expected_cost) ? 1 : 0;
  for (const auto& l : a.vap_plus.levels) plus_feasible += std::isfinite(l.expected_cost) ? 1 : 0;
  ASSERT_LT(vap_feasible, 3);  // VAP ranks a first: level 1 (a only) is infeasible
  QChart* chart = view.chart_view()->chart();
  EXPECT_EQ(line_series(chart, "VAP")->count(), vap_feasible);
  EXPECT_EQ(line_series(chart, "VAP+")->count(), plus_feasible);
  EXPECT_TRUE(view.chart_note_text().contains("infeasible at level")) << view.chart_note_text().toStdString();
  EXPECT_EQ(view.level_table()->item(2, 0)->text(), QString("infeasible"));
}

TEST_F(PlanViewTest, SwitchingTheChoiceEmits) {
  QSignalSpy spy(&view, &PlanView::choice_changed);
  EXPECT_EQ(view.choice().source, PlanSource::kVapPlusOptimal);
  EXPECT_EQ(view.choice().level, 4);
  EXPECT_FALSE(view.level_spin_box()->isEnabled());

  QTest::mouseClick(view.source_button(PlanSource::kVapOperatorLevel), Qt::LeftButton);
  ASSERT_EQ(spy.count(), 1);
  auto last = [&] { return qvariant_cast<PlanChoice>(spy.last().at(0)); };
  EXPECT_EQ(last().source, PlanSource::kVapOperatorLevel);
  EXPECT_EQ(last().level, 0);
  EXPECT_FALSE(view.level_spin_box()->isEnabled());
  EXPECT_TRUE(view.summary_text().contains("VAP level 0 of 5"));

  view.set_operator_level(3);  // from the autonomy panel
  ASSERT_EQ(spy.count(), 2);
  EXPECT_EQ(last().source, PlanSource::kVapOperatorLevel);
  EXPECT_EQ(last().level, 3);

  QTest::mouseClick(view.source_button(PlanSource::kVapPlusChosenLevel), Qt::LeftButton);
  ASSERT_EQ(spy.count(), 3);
  EXPECT_EQ(last().source, PlanSource::kVapPlusChosenLevel);
  EXPECT_TRUE(view.level_spin_box()->isEnabled());
  view.level_spin_box()->setFocus();
  QTest::keyClick(view.level_spin_box(), Qt::Key_Up);
  QTest::keyClick(view.level_spin_box(), Qt::Key_Up);
  ASSERT_EQ(spy.count(), 5);
  EXPECT_EQ(last().source, PlanSource::kVapPlusChosenLevel);
  EXPECT_EQ(last().level, 2);
  EXPECT_TRUE(view.summary_text().contains("VAP+ level 2 of 5"));
  EXPECT_TRUE(view.summary_text().contains("45.57 s"));
  view.set_operator_level(1);  // not the VAP source: no signal
  EXPECT_EQ(spy.count(), 5);

  QTest::mouseClick(view.source_button(PlanSource::kVapPlusOptimal), Qt::LeftButton);
  ASSERT_EQ(spy.count(), 6);
  EXPECT_EQ(last().source, PlanSource::kVapPlusOptimal);
  EXPECT_FALSE(view.level_spin_box()->isEnabled());
  EXPECT_TRUE(view.summary_text().contains("38.21 s"));

  view.set_choice({PlanSource::kVapPlusChosenLevel, 9});  // clamped to K
  ASSERT_EQ(spy.count(), 7);
  EXPECT_EQ(last().level, 5);
  EXPECT_TRUE(view.source_button(PlanSource::kVapPlusChosenLevel)->isChecked());
  EXPECT_EQ(view.level_spin_box()->value(), 5);
  view.set_choice({PlanSource::kVapPlusChosenLevel, 5});  // unchanged
  EXPECT_EQ(spy.count(), 7);
  // The chosen plan is the table's column.
  EXPECT_EQ(vap::ui::plan_for(view.task(), view.analysis(), view.choice()),
            vap::planner::plan_with_autonomous(view.task(), view.analysis().vap_plus.levels[5].autonomous));
}

TEST_F(PlanViewTest, NewTaskUpdatesTheTable) {
  view.set_choice({PlanSource::kVapPlusChosenLevel, 5});
  QSignalSpy analysed(&view, &PlanView::analysis_changed);
  QSignalSpy changed(&view, &PlanView::choice_changed);
  const Task disinfection = load("disinfection-average.yaml");
  view.set_task(disinfection);
  EXPECT_EQ(analysed.count(), 1);
  EXPECT_EQ(changed.count(), 0);  // level 5 fits 0..7
  EXPECT_EQ(view.task().name, disinfection.name);
  EXPECT_EQ(view.level_table()->rowCount(), static_cast<int>(disinfection.subtasks.size()) + 1);
  EXPECT_EQ(view.level_table()->columnCount(), 8);
  EXPECT_EQ(view.level_spin_box()->maximum(), 7);
  EXPECT_EQ(view.highlighted_level(), view.analysis().vap_plus.optimal_level);
  EXPECT_EQ(line_series(view.chart_view()->chart(), "VAP+")->count(), 8);

  view.set_choice({PlanSource::kVapPlusChosenLevel, 7});
  view.set_task(task);  // back to K = 5: the chosen level is clamped
  EXPECT_EQ(view.level_table()->columnCount(), 6);
  ASSERT_EQ(changed.count(), 2);
  EXPECT_EQ(qvariant_cast<PlanChoice>(changed.last().at(0)).level, 5);
  EXPECT_EQ(view.level_spin_box()->value(), 5);
}

TEST_F(PlanViewTest, FixedSubtasksShowTheirOnlyMode) {
  view.set_task(vap::planner::parse_task(kFixedTask, "with-fixed.yaml"));
  QTableWidget* table = view.level_table();
  ASSERT_EQ(table->rowCount(), 4);
  ASSERT_EQ(table->columnCount(), 3);
  EXPECT_EQ(table->verticalHeaderItem(1)->text(), QString("Fixed step (fixed)"));
  for (int c = 0; c < 3; ++c) EXPECT_EQ(table->item(1, c)->text(), QString("M"));
}

TEST_F(PlanViewTest, ErrorStateAndRecovery) {
  view.set_error("bad.yaml:3:5: error: unknown subtask 'foo'");
  EXPECT_TRUE(view.has_error());
  EXPECT_TRUE(view.error_text().contains("unknown subtask"));
  EXPECT_FALSE(view.level_table()->isVisible());
  auto* label = view.findChild<QLabel*>("planError");
  ASSERT_NE(label, nullptr);
  EXPECT_TRUE(label->isVisible());
  QApplication::processEvents();
  EXPECT_TRUE(view.grab().save(screenshot_path("plan_view_error.png")));
  view.set_task(task);
  EXPECT_FALSE(view.has_error());
  EXPECT_TRUE(view.level_table()->isVisible());
  EXPECT_FALSE(label->isVisible());
}

TEST_F(PlanViewTest, ExactOptimumSkippedAboveTheLimit) {
  // 17 switchable subtasks in a chain: above kPlanViewExactLimit.
  std::string text = "format: vap-task/1\nname: long-chain\nsubtasks:\n";
  for (int i = 0; i < 17; ++i) {
    text += "  - {id: s" + std::to_string(i) + ", autonomous: {p: 0.9, cost: 1}, manual: {p: 0.95, cost: 2}}\n";
  }
  text += "graph:\n  start: S\n  goal: G\n  nodes:\n    - {id: S, next: [{to: n0}]}\n";
  for (int i = 0; i < 17; ++i) {
    text += "    - {id: n" + std::to_string(i) + ", subtask: s" + std::to_string(i) +
            ", next: [{to: " + (i == 16 ? std::string("G") : "n" + std::to_string(i + 1)) +
            "}], on_failure: {cost: 1, goto: S}}\n";
  }
  text += "    - {id: G}\n";
  view.set_task(vap::planner::parse_task(text, "long.yaml"));
  EXPECT_FALSE(view.analysis().exact.has_value());
  EXPECT_TRUE(view.chart_note_text().contains("not computed (K > 16)")) << view.chart_note_text().toStdString();
  EXPECT_EQ(scatter_series(view.chart_view()->chart(), "Exact optimum"), nullptr);
  EXPECT_EQ(view.level_table()->columnCount(), 18);
}

TEST_F(PlanViewTest, Screenshot) {
  QApplication::processEvents();
  EXPECT_TRUE(view.grab().save(screenshot_path("plan_view.png")));
  view.set_task(load("disinfection-average.yaml"));
  view.set_choice({PlanSource::kVapPlusChosenLevel, 3});
  QApplication::processEvents();
  EXPECT_TRUE(view.grab().save(screenshot_path("plan_view_disinfection.png")));
}

}  // namespace
