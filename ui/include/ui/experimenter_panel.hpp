// The experimenter panel: who and what is being
// recorded (subject, condition, session folder, notes), the trial controls
// (start, stop, abort, mark a soft error or a hard fault), the trial counter
// and elapsed time, and the session summary with the current estimates.
// Plain data in, signals out: the composition root records and estimates.
//
// Guarding the data: while a trial runs (set_trial_running), Close session
// first asks for confirmation (a modal question, No by default) and emits
// close_session_requested only on Yes. When the summary says recording
// failed, a "Continue without recording" button appears: the station refuses
// new trials until recording works again or the experimenter presses it.
#pragma once

#include <QMetaType>
#include <QString>
#include <QWidget>
#include <vector>

class QLabel;
class QLineEdit;
class QPushButton;
class QTableWidget;

namespace vap::ui {

struct SessionForm {
  QString subject;
  QString condition;
  QString folder;
};

// One row of the current estimates (vap-stats' module table).
struct EstimateRow {
  QString subtask;
  QString mode;  // "autonomous" / "manual"
  int n = 0;
  double p = 0.0, p_low = 0.0, p_high = 0.0;
  double cost = 0.0, cost_sd = 0.0;
};

struct SessionSummary {
  bool recording = false;
  QString status;  // e.g. "recording to /data/s01 (12 lines)", or why recording stopped
  bool failed = false;
  int trials = 0, successes = 0;
  double mean_duration_s = 0.0;
  std::vector<EstimateRow> estimates;
};

struct TrialClock {
  int trial = 0;  // the session's trial counter (0: none yet)
  bool running = false;
  double elapsed_s = 0.0;
};

class ExperimenterPanel : public QWidget {
  Q_OBJECT
 public:
  explicit ExperimenterPanel(QWidget* parent = nullptr);

  SessionForm form() const;
  void set_form(const SessionForm& form);
  void set_summary(const SessionSummary& summary);
  void set_clock(const TrialClock& clock);
  const SessionSummary& summary() const { return summary_; }
  // A trial is running: closing the session needs a confirmation.
  void set_trial_running(bool running);
  bool trial_running() const { return trial_running_; }

  QLineEdit* subject_edit() const { return subject_; }
  QLineEdit* condition_edit() const { return condition_; }
  QLineEdit* folder_edit() const { return folder_; }
  QLineEdit* note_edit() const { return note_; }
  QPushButton* open_button() const { return open_; }
  QPushButton* close_button() const { return close_; }
  QPushButton* continue_without_recording_button() const { return continue_; }
  QPushButton* start_button() const { return start_; }
  QPushButton* stop_button() const { return stop_; }
  QPushButton* abort_button() const { return abort_; }
  QPushButton* soft_error_button() const { return soft_; }
  QPushButton* hard_fault_button() const { return hard_; }
  QTableWidget* estimates_table() const { return table_; }
  QString clock_text() const;
  QString summary_text() const;

 signals:
  void open_session_requested(const vap::ui::SessionForm& form);
  void close_session_requested();
  // Recording failed and the experimenter goes on without it.
  void continue_without_recording_requested();
  void note_requested(const QString& text);
  void start_trial_requested();
  void stop_trial_requested();   // ends the trial as a failure (it counts)
  void abort_trial_requested();  // ends it aborted (ignored by the statistics)
  void soft_error_requested();
  void hard_fault_requested();

 private:
  void connect_controls();
  void on_close_clicked();

  SessionSummary summary_;
  TrialClock clock_;
  bool trial_running_ = false;
  QLineEdit* subject_ = nullptr;
  QLineEdit* condition_ = nullptr;
  QLineEdit* folder_ = nullptr;
  QLineEdit* note_ = nullptr;
  QPushButton* open_ = nullptr;
  QPushButton* close_ = nullptr;
  QPushButton* continue_ = nullptr;
  QPushButton* note_button_ = nullptr;
  QPushButton* start_ = nullptr;
  QPushButton* stop_ = nullptr;
  QPushButton* abort_ = nullptr;
  QPushButton* soft_ = nullptr;
  QPushButton* hard_ = nullptr;
  QLabel* status_ = nullptr;
  QLabel* clock_label_ = nullptr;
  QLabel* summary_label_ = nullptr;
  QTableWidget* table_ = nullptr;
};

}  // namespace vap::ui

Q_DECLARE_METATYPE(vap::ui::SessionForm)
