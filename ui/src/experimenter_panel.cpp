#include "ui/experimenter_panel.hpp"

#include <QFormLayout>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QPushButton>
#include <QTableWidget>
#include <QVBoxLayout>

namespace vap::ui {
namespace {

QPushButton* button(const QString& text) {
  auto* b = new QPushButton(text);
  b->setFocusPolicy(Qt::NoFocus);  // keys go to the window's shortcuts
  return b;
}

}  // namespace

ExperimenterPanel::ExperimenterPanel(QWidget* parent) : QWidget(parent) {
  subject_ = new QLineEdit;
  subject_->setPlaceholderText(tr("e.g. s01"));
  condition_ = new QLineEdit;
  condition_->setPlaceholderText(tr("e.g. uncluttered, VAP+"));
  folder_ = new QLineEdit;
  folder_->setPlaceholderText(tr("session folder, e.g. sessions/s01"));
  note_ = new QLineEdit;
  note_->setPlaceholderText(tr("a note for the record (Enter adds it)"));
  open_ = button(tr("Open session"));
  close_ = button(tr("Close session"));
  note_button_ = button(tr("Add note"));
  continue_ = button(tr("Continue without recording"));
  continue_->setToolTip(tr("Run trials although nothing is recorded"));

  auto* fields = new QFormLayout;
  fields->addRow(tr("Subject"), subject_);
  fields->addRow(tr("Condition"), condition_);
  auto* folder_row = new QHBoxLayout;
  folder_row->addWidget(folder_, 1);
  folder_row->addWidget(open_);
  folder_row->addWidget(close_);
  fields->addRow(tr("Session"), folder_row);
  auto* note_row = new QHBoxLayout;
  note_row->addWidget(note_, 1);
  note_row->addWidget(note_button_);
  fields->addRow(tr("Notes"), note_row);

  status_ = new QLabel;
  status_->setWordWrap(true);
  clock_label_ = new QLabel;
  clock_label_->setStyleSheet("font-size: 14pt; font-weight: bold;");

  start_ = button(tr("Start trial"));
  stop_ = button(tr("Stop trial (failure)"));
  abort_ = button(tr("Abort trial"));
  soft_ = button(tr("Mark soft error"));
  hard_ = button(tr("Mark hard fault"));
  auto* trial_row = new QGridLayout;
  trial_row->addWidget(clock_label_, 0, 0, 1, 3);
  trial_row->addWidget(start_, 1, 0);
  trial_row->addWidget(stop_, 1, 1);
  trial_row->addWidget(abort_, 1, 2);
  trial_row->addWidget(soft_, 2, 0);
  trial_row->addWidget(hard_, 2, 1);

  summary_label_ = new QLabel;
  table_ = new QTableWidget(0, 5);
  table_->setHorizontalHeaderLabels({tr("Subtask"), tr("Mode"), tr("n"), tr("p [95%]"), tr("cost ± sd")});
  table_->verticalHeader()->setVisible(false);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setFocusPolicy(Qt::NoFocus);

  auto* layout = new QVBoxLayout(this);
  layout->addLayout(fields);
  layout->addWidget(status_);
  layout->addWidget(continue_, 0, Qt::AlignLeft);
  layout->addLayout(trial_row);
  layout->addWidget(summary_label_);
  layout->addWidget(table_, 1);

  connect_controls();
  set_summary(summary_);
  set_clock(clock_);
}

void ExperimenterPanel::connect_controls() {
  connect(open_, &QPushButton::clicked, this, [this] { emit open_session_requested(form()); });
  connect(close_, &QPushButton::clicked, this, &ExperimenterPanel::on_close_clicked);
  connect(continue_, &QPushButton::clicked, this, &ExperimenterPanel::continue_without_recording_requested);
  auto add_note = [this] {
    const QString text = note_->text().trimmed();
    if (text.isEmpty()) return;
    emit note_requested(text);
    note_->clear();
  };
  connect(note_button_, &QPushButton::clicked, this, add_note);
  connect(note_, &QLineEdit::returnPressed, this, add_note);
  connect(start_, &QPushButton::clicked, this, &ExperimenterPanel::start_trial_requested);
  connect(stop_, &QPushButton::clicked, this, &ExperimenterPanel::stop_trial_requested);
  connect(abort_, &QPushButton::clicked, this, &ExperimenterPanel::abort_trial_requested);
  connect(soft_, &QPushButton::clicked, this, &ExperimenterPanel::soft_error_requested);
  connect(hard_, &QPushButton::clicked, this, &ExperimenterPanel::hard_fault_requested);
}

void ExperimenterPanel::set_trial_running(bool running) { trial_running_ = running; }

void ExperimenterPanel::on_close_clicked() {
  if (trial_running_ &&
      QMessageBox::question(this, tr("Close session"), tr("A trial is running. Close the session anyway?"),
                            QMessageBox::Yes | QMessageBox::No, QMessageBox::No) != QMessageBox::Yes)
    return;
  emit close_session_requested();
}

SessionForm ExperimenterPanel::form() const {
  return SessionForm{subject_->text().trimmed(), condition_->text().trimmed(), folder_->text().trimmed()};
}

void ExperimenterPanel::set_form(const SessionForm& f) {
  subject_->setText(f.subject);
  condition_->setText(f.condition);
  folder_->setText(f.folder);
}

void ExperimenterPanel::set_summary(const SessionSummary& s) {
  summary_ = s;
  status_->setText(s.status.isEmpty() ? tr("Not recording: fill in the subject and folder, then Open session")
                                      : s.status);
  status_->setStyleSheet(s.failed ? "color: #c62828; font-weight: bold;"
                                  : (s.recording ? "color: #1b7f2a; font-weight: bold;" : ""));
  for (QWidget* w : {static_cast<QWidget*>(subject_), static_cast<QWidget*>(condition_), static_cast<QWidget*>(folder_),
                     static_cast<QWidget*>(open_)}) {
    w->setEnabled(!s.recording);
  }
  close_->setEnabled(s.recording);
  continue_->setVisible(s.failed);
  note_button_->setEnabled(s.recording);
  summary_label_->setText(summary_text());
  table_->setRowCount(static_cast<int>(s.estimates.size()));
  for (int r = 0; r < static_cast<int>(s.estimates.size()); ++r) {
    const EstimateRow& e = s.estimates[static_cast<std::size_t>(r)];
    const QStringList cells = {
        e.subtask, e.mode, QString::number(e.n),
        QString("%1 [%2, %3]").arg(e.p, 0, 'f', 2).arg(e.p_low, 0, 'f', 2).arg(e.p_high, 0, 'f', 2),
        QString("%1 ± %2").arg(e.cost, 0, 'f', 2).arg(e.cost_sd, 0, 'f', 2)};
    for (int c = 0; c < cells.size(); ++c) table_->setItem(r, c, new QTableWidgetItem(cells[c]));
  }
}

QString ExperimenterPanel::summary_text() const {
  const SessionSummary& s = summary_;
  if (s.trials == 0) return tr("No completed trials in this session yet");
  return tr("%1 trials, %2 succeeded, mean duration %3 s")
      .arg(s.trials)
      .arg(s.successes)
      .arg(s.mean_duration_s, 0, 'f', 1);
}

void ExperimenterPanel::set_clock(const TrialClock& c) {
  clock_ = c;
  clock_label_->setText(clock_text());
  start_->setEnabled(!c.running);
  for (QPushButton* b : {stop_, abort_, soft_, hard_}) b->setEnabled(c.running);
}

QString ExperimenterPanel::clock_text() const {
  if (clock_.trial == 0) return tr("Trial -");
  const int total = static_cast<int>(clock_.elapsed_s);
  return tr("Trial %1  %2:%3%4")
      .arg(clock_.trial)
      .arg(total / 60)
      .arg(total % 60, 2, 10, QChar('0'))
      .arg(clock_.running ? QString() : tr("  (ended)"));
}

}  // namespace vap::ui
