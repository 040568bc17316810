#include "ui/task_strip.hpp"

#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QSignalBlocker>
#include <QVBoxLayout>

namespace vap::ui {
namespace {

QString chip_style(const ModuleChip& c) {
  switch (c.state) {
    case ModuleChip::State::kDone:
      return "background: #2e7d32; color: white;";
    case ModuleChip::State::kRunning:
      return "background: #1565c0; color: white; border: 2px solid #0d47a1;";
    case ModuleChip::State::kSoftError:
      return "background: #f9a825; color: black;";
    case ModuleChip::State::kHardFault:
      return "background: #c62828; color: white;";
  }
  return {};
}

QPushButton* button(const QString& text, QWidget* parent) {
  auto* b = new QPushButton(text, parent);
  b->setFocusPolicy(Qt::NoFocus);  // keys go to the window's shortcuts
  return b;
}

}  // namespace

TaskStrip::TaskStrip(QWidget* parent) : QWidget(parent) {
  trial_ = new QLabel;
  trial_->setStyleSheet("font-weight: bold;");
  chips_ = new QHBoxLayout;
  chips_->setSpacing(4);
  auto* top = new QHBoxLayout;
  top->addWidget(trial_);
  top->addLayout(chips_, 1);

  prompt_ = new QLabel;
  prompt_->setWordWrap(true);
  branch_box_ = new QComboBox;
  branch_box_->setFocusPolicy(Qt::NoFocus);
  branch_box_->setToolTip(tr("Branch to take after this module (B cycles)"));
  start_ = button(tr("Start trial (Enter)"), this);
  success_ = button(tr("Success (S)"), this);
  soft_ = button(tr("Soft error: retry (E)"), this);
  hard_ = button(QString(), this);  // its text says what F does now (set_progress)
  abort_ = button(tr("Abort trial (Esc)"), this);
  resume_ = button(tr("Resume (R)"), this);
  auto* controls = new QHBoxLayout;
  controls->addWidget(prompt_, 1);
  controls->addWidget(branch_box_);
  for (QPushButton* b : {start_, resume_, success_, soft_, hard_, abort_}) controls->addWidget(b);

  auto* layout = new QVBoxLayout(this);
  layout->addLayout(top);
  layout->addLayout(controls);

  connect(start_, &QPushButton::clicked, this, &TaskStrip::start_requested);
  connect(success_, &QPushButton::clicked, this, &TaskStrip::success_requested);
  connect(soft_, &QPushButton::clicked, this, &TaskStrip::soft_error_requested);
  connect(hard_, &QPushButton::clicked, this, &TaskStrip::hard_fault_requested);
  connect(abort_, &QPushButton::clicked, this, &TaskStrip::abort_requested);
  connect(resume_, &QPushButton::clicked, this, &TaskStrip::resume_requested);
  connect(branch_box_, qOverload<int>(&QComboBox::activated), this, &TaskStrip::branch_requested);
  set_progress(progress_);
}

void TaskStrip::set_progress(const TrialProgress& p) {
  progress_ = p;
  if (p.trial == 0) {
    trial_->setText(tr("No trial yet"));
  } else if (p.running) {
    trial_->setText(tr("Trial %1").arg(p.trial));
  } else {
    trial_->setText(tr("Trial %1: %2").arg(p.trial).arg(p.outcome.toUpper()));
  }
  while (QLayoutItem* item = chips_->takeAt(0)) {
    delete item->widget();
    delete item;
  }
  for (const ModuleChip& c : p.chips) {
    auto* chip = new QLabel(QString("%1 %2").arg(c.subtask, c.autonomous ? "[A]" : "[M]"));
    chip->setStyleSheet(chip_style(c) + " padding: 3px 6px; border-radius: 3px;");
    chips_->addWidget(chip);
  }
  chips_->addStretch(1);
  const bool paused = p.running && p.paused;
  if (paused) {
    prompt_->setText(tr("PAUSED: %1. Resume (R), mark the module failed (F) or abort the trial (Esc)?")
                         .arg(p.pause_reason.isEmpty() ? tr("the module is stopped") : p.pause_reason));
    prompt_->setStyleSheet("font-size: 13pt; font-weight: bold; color: #b71c1c;");
  } else {
    prompt_->setText(p.prompt);
    prompt_->setStyleSheet("font-size: 13pt;");
  }
  {
    const QSignalBlocker block(branch_box_);
    branch_box_->clear();
    branch_box_->addItems(p.branches);
    branch_box_->setCurrentIndex(p.branch);
  }
  branch_box_->setVisible(p.branches.size() > 1);
  start_->setEnabled(!p.running);
  resume_->setVisible(paused);
  resume_->setEnabled(paused);
  for (QPushButton* b : {success_, soft_}) b->setEnabled(p.running && p.can_report && !paused);
  hard_->setText(paused ? tr("Mark failed (F)") : tr("Hard fault (F)"));
  hard_->setEnabled(paused || (p.running && p.can_report));
  abort_->setEnabled(p.running);
}

}  // namespace vap::ui
