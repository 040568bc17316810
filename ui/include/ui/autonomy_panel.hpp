// The autonomy panel: the operator's VAP slider (docs/task-files.md §6,
// thesis alg. 2.1) from 0 (all manual) to K (all autonomous), what each level
// hands to the robot, the VAP ranking with the subtasks autonomous at the
// current level marked, and the expected cost of the current level.
#pragma once

#include <QString>
#include <QWidget>

#include "planner/analysis.hpp"
#include "planner/task.hpp"

class QLabel;
class QListWidget;
class QSlider;
class QTableWidget;

namespace vap::ui {

class SliderTickLabels;

class AutonomyPanel : public QWidget {
  Q_OBJECT

 public:
  explicit AutonomyPanel(QWidget* parent = nullptr);
  ~AutonomyPanel() override;

  // Keeps copies of both (`analysis` must be planner::analyze of `task`, e.g.
  // PlanView::analysis()). The level is kept, clamped to the new 0..K
  // (level_changed is emitted if the clamp changes it).
  void set_task(const planner::Task& task, const planner::Analysis& analysis);
  bool has_task() const { return has_task_; }

  // The VAP level: the first `level()` subtasks of the VAP ranking run
  // autonomously.
  int level() const;
  int max_level() const;  // K; 0 without a task
  // Clamped to 0..K. Emits level_changed() when the level changes, whether
  // through set_level(), the keyboard or the mouse.
  void set_level(int level);

  // What the panel shows, for tests and the main window.
  QSlider* slider() const { return slider_; }
  QString level_text() const;          // "Level 3 of 5"
  QString expected_cost_text() const;  // "E = 46.90 s", "E = infeasible"
  // "0: all manual", "1: + Height (P4) (p=0.90)", ..., "5: all autonomous (+ ...)"
  QString level_label(int level) const;
  int emphasised_level() const { return emphasised_; }  // the label shown emphasised
  QTableWidget* ranking_table() const { return ranking_; }
  QListWidget* level_list() const { return levels_; }

 signals:
  void level_changed(int level);

 private:
  void rebuild();
  void update_level(int level);

  planner::Task task_;
  planner::Analysis analysis_;
  bool has_task_ = false;
  int emphasised_ = -1;

  QLabel* title_ = nullptr;
  QLabel* level_label_ = nullptr;
  QLabel* cost_label_ = nullptr;
  QSlider* slider_ = nullptr;
  SliderTickLabels* ticks_ = nullptr;
  QListWidget* levels_ = nullptr;
  QTableWidget* ranking_ = nullptr;
  QLabel* note_ = nullptr;
};

}  // namespace vap::ui
