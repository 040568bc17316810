// The plan view: the VAP+ level table of thesis table 5.2, the cost
// curves of VAP and VAP+ against the autonomy level (thesis fig. 5.4, 6.3) and
// the choice of the plan the station runs. Also the pure plan-choice logic the
// main window uses to turn that choice into a planner::Plan.
//
// Levels count autonomous subtasks everywhere (docs/task-files.md §4-5): 0 = all
// switchable subtasks manual, K = all autonomous.
#pragma once

#include <QMetaType>
#include <QString>
#include <QWidget>
#include <string>

#include "planner/analysis.hpp"
#include "planner/executive.hpp"
#include "planner/task.hpp"

class QButtonGroup;
class QPushButton;
class QChartView;
class QLabel;
class QRadioButton;
class QSpinBox;
class QResizeEvent;
class QSplitter;
class QStackedWidget;
class QTableWidget;

namespace vap::ui {

// ---- Plan choice: pure logic ----------------------------------------------

enum class PlanSource {
  kVapOperatorLevel,    // VAP (docs/task-files.md §6): the operator's slider level
  kVapPlusOptimal,      // VAP+ (§5): the level of least expected cost
  kVapPlusChosenLevel,  // VAP+: a level picked in the plan view
};

struct PlanChoice {
  PlanSource source = PlanSource::kVapPlusOptimal;
  // The operator's VAP level (kVapOperatorLevel) or the chosen VAP+ level
  // (kVapPlusChosenLevel). Ignored by plan_for() for kVapPlusOptimal;
  // PlanView::choice() fills it with the optimal level there, for display.
  int level = 0;
};
// Equal when the sources match and, except for kVapPlusOptimal, the levels.
bool operator==(const PlanChoice& a, const PlanChoice& b);
bool operator!=(const PlanChoice& a, const PlanChoice& b);

// The radio-button labels: "VAP: operator's level", "VAP+: optimal level",
// "VAP+: chosen level".
QString source_label(PlanSource source);
// The planner name of session events (docs/sessions.md): "vap" or "vap+".
const char* planner_name(PlanSource source);

// The autonomy level the choice runs: choice.level, or the VAP+ optimal level.
// Throws std::invalid_argument when the level is outside 0..K, or for
// kVapPlusOptimal when every VAP+ level is infeasible (no optimum).
int autonomy_level(const planner::Analysis& analysis, const PlanChoice& choice);
// The plan of the choice: VAP level k runs the first k subtasks of the VAP
// ranking autonomously (analysis.vap_levels[k]); a VAP+ level runs that
// level's autonomous set. Fixed subtasks hold their only mode. Throws
// std::invalid_argument as autonomy_level() does, and when `analysis` was not
// computed for `task` (subtask indices out of range, wrong number of levels).
planner::Plan plan_for(const planner::Task& task, const planner::Analysis& analysis, const PlanChoice& choice);
// What Executive::set_plan() takes with that plan: {level, planner_name}.
planner::PlanInfo plan_info(const planner::Analysis& analysis, const PlanChoice& choice);

// Costs as vap-plan prints them: two decimals, or "infeasible".
QString cost_text(double value);
// cost_text() plus the unit when finite and the unit is not empty ("38.21 s").
QString cost_with_unit(double value, const std::string& unit);

// Largest K for which the plan view computes the exact optimum, so that the
// GUI never stalls on 2^K plans.
constexpr int kPlanViewExactLimit = 16;

// ---- The widget ---------------------------------------------------------------

class PlanView : public QWidget {
  Q_OBJECT

 public:
  explicit PlanView(QWidget* parent = nullptr);
  ~PlanView() override;

  // Keeps a copy of `task` and recomputes the analysis (planner::analyze with
  // the exact optimum up to kPlanViewExactLimit switchable subtasks). Call it
  // again whenever the task file or its statistics change. Clears an error
  // state. Levels of the choice are clamped to the new 0..K (choice_changed
  // is emitted if that changes the choice). Emits analysis_changed().
  void set_task(const planner::Task& task);
  // Shows `message` instead of the table and chart (e.g. a task file that
  // failed to load) until the next set_task(). task() and analysis() keep the
  // last good values.
  void set_error(const QString& message);
  bool has_error() const { return has_error_; }
  bool has_task() const { return has_task_; }

  const planner::Task& task() const { return task_; }
  const planner::Analysis& analysis() const { return analysis_; }

  PlanChoice choice() const;
  // Selects the source and sets its level (clamped to 0..K): the operator's
  // level for kVapOperatorLevel, the spin box for kVapPlusChosenLevel.
  // Emits choice_changed() when the choice changes.
  void set_choice(PlanChoice choice);

  // The level column marked as the optimum (analysis().vap_plus.optimal_level,
  // -1 when there is none or no task).
  int highlighted_level() const;

  // Children, for tests and for the main window's layout.
  QTableWidget* level_table() const { return table_; }
  QChartView* chart_view() const { return chart_view_; }
  QSpinBox* level_spin_box() const { return level_spin_; }
  QRadioButton* source_button(PlanSource source) const;
  QString summary_text() const;     // the "Runs: ..." line under the switch
  QString error_text() const;       // the message given to set_error(), empty without an error
  QString chart_note_text() const;  // infeasible levels, exact optimum skipped
  QPushButton* load_estimates_button() const { return load_estimates_; }
  QPushButton* save_task_button() const { return save_task_; }
  // "Use session estimates" is enabled while a session has estimates,
  // "Save task" while the live task holds estimates not saved yet.
  void set_estimates_available(bool available, bool unsaved);

 public slots:
  // The operator's VAP slider level (connect AutonomyPanel::level_changed).
  // Emits choice_changed() when the VAP source is selected and it changes.
  void set_operator_level(int level);

 signals:
  void choice_changed(vap::ui::PlanChoice choice);
  // After set_task() recomputed the analysis.
  void analysis_changed();
  void load_estimates_requested();
  void save_task_requested();

 protected:
  void resizeEvent(QResizeEvent* event) override;

 private:
  int max_level() const;
  void rebuild_table();
  void rebuild_chart();
  void update_choice_widgets();
  void update_summary();
  void on_choice_edited();
  void fit_table();

  planner::Task task_;
  planner::Analysis analysis_;
  bool has_task_ = false;
  bool has_error_ = false;
  QString error_message_;
  PlanSource source_ = PlanSource::kVapPlusOptimal;
  int operator_level_ = 0;
  int chosen_level_ = 0;
  bool updating_ = false;

  QStackedWidget* stack_ = nullptr;
  QSplitter* splitter_ = nullptr;
  QLabel* title_ = nullptr;
  QLabel* error_label_ = nullptr;
  QPushButton* load_estimates_ = nullptr;
  QPushButton* save_task_ = nullptr;
  QTableWidget* table_ = nullptr;
  QLabel* table_note_ = nullptr;
  QChartView* chart_view_ = nullptr;
  QLabel* chart_note_ = nullptr;
  QButtonGroup* source_group_ = nullptr;
  QRadioButton* source_buttons_[3] = {nullptr, nullptr, nullptr};
  QSpinBox* level_spin_ = nullptr;
  QLabel* summary_ = nullptr;
};

}  // namespace vap::ui

Q_DECLARE_METATYPE(vap::ui::PlanChoice)
