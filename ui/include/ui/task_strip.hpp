// The task strip: the trial's progress through
// the task graph — one chip per module run so far, the running one
// highlighted with its mode — the trial number and outcome, the executive's
// prompt, and the operator's controls: start a trial, report the running
// module's outcome (success, soft error = retry, hard fault), abort, and pick
// another enabled branch at a node with several. When the running module is
// paused (an e-stop stopped it), the strip says why and offers the operator's
// three choices: Resume (R), Mark failed (F: a hard fault) or Abort (Esc);
// nothing else applies until one is taken. Plain data in, signals out.
#pragma once

#include <QString>
#include <QStringList>
#include <QWidget>
#include <vector>

class QComboBox;
class QHBoxLayout;
class QLabel;
class QPushButton;

namespace vap::ui {

struct ModuleChip {
  QString subtask;  // display name
  bool autonomous = false;
  enum class State { kDone, kRunning, kSoftError, kHardFault } state = State::kRunning;
};

struct TrialProgress {
  int trial = 0;  // 0: none yet
  bool running = false;
  QString outcome;                // of the last trial when not running: "success", "failure", "aborted"
  std::vector<ModuleChip> chips;  // this trial, in order
  QString prompt;                 // what the operator is asked to do now
  QStringList branches;           // enabled groups at the current node (labels); empty or one: no choice
  int branch = -1;                // index into branches of the group the outcome will follow
  bool can_report = false;        // a module runs: the outcome buttons apply
  bool paused = false;            // the running module waits for the operator's choice
  QString pause_reason;           // why, e.g. "E-STOP during Lift"
};

class TaskStrip : public QWidget {
  Q_OBJECT
 public:
  explicit TaskStrip(QWidget* parent = nullptr);
  void set_progress(const TrialProgress& progress);
  const TrialProgress& progress() const { return progress_; }

  QPushButton* start_button() const { return start_; }
  QPushButton* success_button() const { return success_; }
  QPushButton* soft_error_button() const { return soft_; }
  QPushButton* hard_fault_button() const { return hard_; }
  QPushButton* abort_button() const { return abort_; }
  QPushButton* resume_button() const { return resume_; }
  QComboBox* branch_box() const { return branch_box_; }

 signals:
  void start_requested();
  void success_requested();
  void soft_error_requested();
  void hard_fault_requested();
  void abort_requested();
  void resume_requested();           // the paused module goes on
  void branch_requested(int index);  // index into TrialProgress::branches

 private:
  TrialProgress progress_;
  QLabel* trial_ = nullptr;
  QHBoxLayout* chips_ = nullptr;
  QLabel* prompt_ = nullptr;
  QComboBox* branch_box_ = nullptr;
  QPushButton* start_ = nullptr;
  QPushButton* success_ = nullptr;
  QPushButton* soft_ = nullptr;
  QPushButton* hard_ = nullptr;
  QPushButton* abort_ = nullptr;
  QPushButton* resume_ = nullptr;
};

}  // namespace vap::ui
