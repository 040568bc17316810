#include "ui/plan_view.hpp"

#include <QButtonGroup>
#include <QChart>
#include <QChartView>
#include <QFont>
#include <QFontMetrics>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLegendMarker>
#include <QLineSeries>
#include <QPainter>
#include <QPen>
#include <QPushButton>
#include <QRadioButton>
#include <QResizeEvent>
#include <QScatterSeries>
#include <QScrollBar>
#include <QSpinBox>
#include <QSplitter>
#include <QStackedWidget>
#include <QStringList>
#include <QTableWidget>
#include <QVBoxLayout>
#include <QValueAxis>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace vap::ui {

// ---- Plan choice ----------------------------------------------------------------

bool operator==(const PlanChoice& a, const PlanChoice& b) {
  if (a.source != b.source) return false;
  return a.source == PlanSource::kVapPlusOptimal || a.level == b.level;
}
bool operator!=(const PlanChoice& a, const PlanChoice& b) { return !(a == b); }

QString source_label(PlanSource source) {
  switch (source) {
    case PlanSource::kVapOperatorLevel:
      return QStringLiteral("VAP: operator's level");
    case PlanSource::kVapPlusOptimal:
      return QStringLiteral("VAP+: optimal level");
    case PlanSource::kVapPlusChosenLevel:
      return QStringLiteral("VAP+: chosen level");
  }
  return {};
}

const char* planner_name(PlanSource source) { return source == PlanSource::kVapOperatorLevel ? "vap" : "vap+"; }

int autonomy_level(const planner::Analysis& analysis, const PlanChoice& choice) {
  const int k = static_cast<int>(analysis.switchable.size());
  if (choice.source == PlanSource::kVapPlusOptimal) {
    const int level = analysis.vap_plus.optimal_level;
    if (level < 0 || level > k) {
      throw std::invalid_argument("VAP+ has no optimal level (every level is infeasible)");
    }
    return level;
  }
  if (choice.level < 0 || choice.level > k) {
    throw std::invalid_argument(std::string(choice.source == PlanSource::kVapOperatorLevel ? "VAP" : "VAP+") +
                                " level " + std::to_string(choice.level) + " is outside 0.." + std::to_string(k));
  }
  return choice.level;
}

planner::Plan plan_for(const planner::Task& task, const planner::Analysis& analysis, const PlanChoice& choice) {
  const int level = autonomy_level(analysis, choice);
  const bool vap = choice.source == PlanSource::kVapOperatorLevel;
  const std::size_t levels = vap ? analysis.vap_levels.size() : analysis.vap_plus.levels.size();
  if (analysis.switchable.size() != task.switchable().size() || levels != analysis.switchable.size() + 1) {
    throw std::invalid_argument("plan_for(): the analysis was not computed for this task");
  }
  const std::vector<int>& autonomous = vap ? analysis.vap_levels[static_cast<std::size_t>(level)].autonomous
                                           : analysis.vap_plus.levels[static_cast<std::size_t>(level)].autonomous;
  for (int s : autonomous) {
    if (s < 0 || s >= static_cast<int>(task.subtasks.size()) || !task.subtasks[s].switchable()) {
      throw std::invalid_argument("plan_for(): the analysis was not computed for this task");
    }
  }
  return planner::plan_with_autonomous(task, autonomous);
}

planner::PlanInfo plan_info(const planner::Analysis& analysis, const PlanChoice& choice) {
  planner::PlanInfo info;
  info.level = autonomy_level(analysis, choice);
  info.planner = planner_name(choice.source);
  return info;
}

QString cost_text(double value) {
  if (!std::isfinite(value)) return QStringLiteral("infeasible");
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.2f", value);
  return QString::fromLatin1(buffer);
}

QString cost_with_unit(double value, const std::string& unit) {
  QString text = cost_text(value);
  if (std::isfinite(value) && !unit.empty()) text += QLatin1Char(' ') + QString::fromStdString(unit);
  return text;
}

// ---- The widget -------------------------------------------------------------------

namespace {

const QColor kAutonomousCell(0xc8, 0xe6, 0xc9);     // green: the robot runs it
const QColor kManualCell(0xfa, 0xfa, 0xfa);         // near white: the operator runs it
const QColor kOptimalAutonomous(0x8c, 0xcf, 0x8f);  // the optimum's column, stronger
const QColor kOptimalManual(0xff, 0xec, 0xb3);      // amber tint
const QColor kFixedText(0x75, 0x75, 0x75);
constexpr int kNameWidth = 130;                // widest subtask name in the table, pixels
const QColor kVapColor(0x1e, 0x88, 0xe5);      // blue
const QColor kVapPlusColor(0xe5, 0x39, 0x35);  // red
const QColor kExactColor(0x2e, 0x7d, 0x32);    // dark green

QString subtask_label(const planner::Subtask& s) { return QString::fromStdString(s.name.empty() ? s.id : s.name); }

QString id_list(const planner::Task& task, const std::vector<int>& subtasks) {
  if (subtasks.empty()) return QStringLiteral("none");
  QStringList names;
  for (int s : subtasks) names << QString::fromStdString(task.subtasks[s].id);
  return names.join(QStringLiteral(", "));
}

}  // namespace

PlanView::PlanView(QWidget* parent) : QWidget(parent) {
  auto* outer = new QVBoxLayout(this);
  outer->setContentsMargins(8, 8, 8, 8);
  outer->setSpacing(6);

  title_ = new QLabel(tr("No task loaded"), this);
  QFont title_font = title_->font();
  title_font.setBold(true);
  title_font.setPointSizeF(title_font.pointSizeF() * 1.15);
  title_->setFont(title_font);
  title_->setObjectName(QStringLiteral("planTitle"));
  outer->addWidget(title_);

  stack_ = new QStackedWidget(this);
  outer->addWidget(stack_, 1);

  // Page 0: table and chart side by side, the switch underneath.
  auto* content = new QWidget(stack_);
  auto* content_layout = new QVBoxLayout(content);
  content_layout->setContentsMargins(0, 0, 0, 0);
  content_layout->setSpacing(6);

  splitter_ = new QSplitter(Qt::Horizontal, content);
  auto* splitter = splitter_;
  splitter->setChildrenCollapsible(false);

  auto* table_box = new QWidget(splitter);
  auto* table_layout = new QVBoxLayout(table_box);
  table_layout->setContentsMargins(0, 0, 0, 0);
  table_layout->setSpacing(4);
  auto* table_caption = new QLabel(tr("<b>VAP+ autonomy levels</b> (A = autonomous, M = manual)"), table_box);
  table_caption->setWordWrap(true);
  table_layout->addWidget(table_caption);
  table_ = new QTableWidget(table_box);
  table_->setObjectName(QStringLiteral("levelTable"));
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionMode(QAbstractItemView::NoSelection);
  table_->setFocusPolicy(Qt::NoFocus);
  table_->setWordWrap(false);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setMinimumSectionSize(34);
  table_->setTextElideMode(Qt::ElideRight);
  QFont table_font = table_->font();
  table_font.setPointSizeF(table_font.pointSizeF() * 0.92);
  table_->setFont(table_font);
  table_->horizontalHeader()->setFont(table_font);
  table_->verticalHeader()->setFont(table_font);
  table_->verticalHeader()->setTextElideMode(Qt::ElideRight);
  table_->setSizeAdjustPolicy(QAbstractScrollArea::AdjustIgnored);
  table_->horizontalHeader()->setHighlightSections(false);
  table_->verticalHeader()->setSectionResizeMode(QHeaderView::Fixed);
  table_->verticalHeader()->setDefaultSectionSize(24);
  table_->verticalHeader()->setHighlightSections(false);
  table_layout->addWidget(table_);
  table_note_ = new QLabel(table_box);
  table_note_->setWordWrap(true);
  table_note_->setObjectName(QStringLiteral("tableNote"));
  table_layout->addWidget(table_note_);
  table_layout->addStretch(1);

  auto* chart_box = new QWidget(splitter);
  auto* chart_layout = new QVBoxLayout(chart_box);
  chart_layout->setContentsMargins(0, 0, 0, 0);
  chart_layout->setSpacing(2);
  auto* chart_caption = new QLabel(tr("<b>Expected cost by level</b> (VAP and VAP+)"), chart_box);
  chart_layout->addWidget(chart_caption);
  chart_view_ = new QChartView(new QChart(), chart_box);
  chart_view_->setObjectName(QStringLiteral("costChart"));
  chart_view_->setRenderHint(QPainter::Antialiasing);
  chart_view_->setMinimumSize(280, 220);
  chart_layout->addWidget(chart_view_, 1);
  chart_note_ = new QLabel(chart_box);
  chart_note_->setWordWrap(true);
  chart_note_->setTextFormat(Qt::RichText);
  chart_note_->setObjectName(QStringLiteral("chartNote"));
  chart_layout->addWidget(chart_note_);

  splitter->addWidget(table_box);
  splitter->addWidget(chart_box);
  splitter->setStretchFactor(0, 1);
  splitter->setStretchFactor(1, 1);
  content_layout->addWidget(splitter, 1);

  auto* choice_box = new QGroupBox(tr("Plan to run"), content);
  auto* choice_layout = new QVBoxLayout(choice_box);
  choice_layout->setContentsMargins(8, 4, 8, 6);
  choice_layout->setSpacing(4);
  auto* buttons_row = new QHBoxLayout();
  source_group_ = new QButtonGroup(this);
  const PlanSource sources[3] = {PlanSource::kVapOperatorLevel, PlanSource::kVapPlusOptimal,
                                 PlanSource::kVapPlusChosenLevel};
  for (int i = 0; i < 3; ++i) {
    source_buttons_[i] = new QRadioButton(source_label(sources[i]), choice_box);
    source_group_->addButton(source_buttons_[i], i);
    buttons_row->addWidget(source_buttons_[i]);
  }
  source_buttons_[1]->setChecked(true);
  level_spin_ = new QSpinBox(choice_box);
  level_spin_->setObjectName(QStringLiteral("chosenLevel"));
  level_spin_->setPrefix(tr("level "));
  level_spin_->setRange(0, 0);
  level_spin_->setEnabled(false);
  level_spin_->setToolTip(tr("The VAP+ level to run (number of autonomous subtasks)"));
  buttons_row->addWidget(level_spin_);
  buttons_row->addStretch(1);
  // From the experimenter's session to the plan: the estimates go
  // into the live task in memory; the task file changes only when saved.
  load_estimates_ = new QPushButton(tr("Use session estimates"), choice_box);
  load_estimates_->setToolTip(
      tr("Replace p and cost by the current session's estimates and re-plan (the file is untouched)"));
  load_estimates_->setEnabled(false);
  load_estimates_->setFocusPolicy(Qt::NoFocus);
  save_task_ = new QPushButton(tr("Save task"), choice_box);
  save_task_->setToolTip(tr("Write the task with the estimates into the session folder"));
  save_task_->setEnabled(false);
  save_task_->setFocusPolicy(Qt::NoFocus);
  buttons_row->addWidget(load_estimates_);
  buttons_row->addWidget(save_task_);
  connect(load_estimates_, &QPushButton::clicked, this, &PlanView::load_estimates_requested);
  connect(save_task_, &QPushButton::clicked, this, &PlanView::save_task_requested);
  choice_layout->addLayout(buttons_row);
  summary_ = new QLabel(choice_box);
  summary_->setObjectName(QStringLiteral("planSummary"));
  summary_->setWordWrap(true);
  summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  choice_layout->addWidget(summary_);
  content_layout->addWidget(choice_box);

  stack_->addWidget(content);

  // Page 1: the error message.
  error_label_ = new QLabel(stack_);
  error_label_->setObjectName(QStringLiteral("planError"));
  error_label_->setWordWrap(true);
  error_label_->setTextFormat(Qt::RichText);
  error_label_->setAlignment(Qt::AlignCenter);
  error_label_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  error_label_->setStyleSheet(
      QStringLiteral("QLabel { color: #b71c1c; background: #fdecea; border: 1px solid #f5c6cb;"
                     " border-radius: 4px; padding: 16px; }"));
  stack_->addWidget(error_label_);

  connect(source_group_, &QButtonGroup::idToggled, this, [this](int, bool checked) {
    if (checked) on_choice_edited();
  });
  connect(level_spin_, qOverload<int>(&QSpinBox::valueChanged), this, [this](int) { on_choice_edited(); });

  rebuild_table();
  rebuild_chart();
  update_choice_widgets();
  update_summary();
}

PlanView::~PlanView() = default;

int PlanView::max_level() const { return has_task_ ? static_cast<int>(analysis_.switchable.size()) : 0; }

void PlanView::set_task(const planner::Task& task) {
  const PlanChoice before = choice();
  const bool had_task = has_task_;
  planner::AnalysisOptions options;
  options.exact = true;
  options.exact_limit = kPlanViewExactLimit;
  analysis_ = planner::analyze(task, options);
  task_ = task;
  has_task_ = true;
  has_error_ = false;
  const int k = max_level();
  operator_level_ = std::clamp(operator_level_, 0, k);
  chosen_level_ = std::clamp(chosen_level_, 0, k);

  const int switchable = static_cast<int>(analysis_.switchable.size());
  QString title = QString::fromStdString(task_.name.empty() ? std::string("(unnamed task)") : task_.name);
  title += tr("  (%1 subtasks, %2 switchable").arg(task_.subtasks.size()).arg(switchable);
  if (!task_.cost_unit.empty()) title += tr(", cost in %1").arg(QString::fromStdString(task_.cost_unit));
  title += QLatin1Char(')');
  title_->setText(title);

  rebuild_table();
  rebuild_chart();
  update_choice_widgets();
  update_summary();
  stack_->setCurrentIndex(0);
  emit analysis_changed();
  const PlanChoice after = choice();
  if (had_task && after != before) emit choice_changed(after);
}

void PlanView::set_estimates_available(bool available, bool unsaved) {
  load_estimates_->setEnabled(available);
  save_task_->setEnabled(unsaved);
}

void PlanView::set_error(const QString& message) {
  has_error_ = true;
  error_message_ = message;
  error_label_->setText(tr("<p style=\"font-size:large\"><b>No plan: the task could not be loaded</b></p><p>%1</p>")
                            .arg(message.toHtmlEscaped().replace(QLatin1Char('\n'), QStringLiteral("<br>"))));
  title_->setText(tr("Task error"));
  stack_->setCurrentIndex(1);
}

QString PlanView::error_text() const { return has_error_ ? error_message_ : QString(); }

PlanChoice PlanView::choice() const {
  PlanChoice c;
  c.source = source_;
  switch (source_) {
    case PlanSource::kVapOperatorLevel:
      c.level = operator_level_;
      break;
    case PlanSource::kVapPlusChosenLevel:
      c.level = chosen_level_;
      break;
    case PlanSource::kVapPlusOptimal:
      c.level = has_task_ ? analysis_.vap_plus.optimal_level : -1;
      break;
  }
  return c;
}

void PlanView::set_choice(PlanChoice c) {
  const PlanChoice before = choice();
  source_ = c.source;
  const int level = std::clamp(c.level, 0, max_level());
  if (c.source == PlanSource::kVapOperatorLevel) operator_level_ = level;
  if (c.source == PlanSource::kVapPlusChosenLevel) chosen_level_ = level;
  update_choice_widgets();
  update_summary();
  const PlanChoice after = choice();
  if (after != before) emit choice_changed(after);
}

void PlanView::set_operator_level(int level) {
  const PlanChoice before = choice();
  operator_level_ = std::clamp(level, 0, max_level());
  update_summary();
  const PlanChoice after = choice();
  if (after != before) emit choice_changed(after);
}

QRadioButton* PlanView::source_button(PlanSource source) const { return source_buttons_[static_cast<int>(source)]; }

int PlanView::highlighted_level() const { return has_task_ ? analysis_.vap_plus.optimal_level : -1; }

QString PlanView::summary_text() const { return summary_->text(); }
QString PlanView::chart_note_text() const { return chart_note_->text(); }

void PlanView::on_choice_edited() {
  if (updating_) return;
  const PlanChoice before = choice();
  source_ = static_cast<PlanSource>(std::max(0, source_group_->checkedId()));
  chosen_level_ = level_spin_->value();
  level_spin_->setEnabled(has_task_ && source_ == PlanSource::kVapPlusChosenLevel);
  update_summary();
  const PlanChoice after = choice();
  if (after != before) emit choice_changed(after);
}

void PlanView::update_choice_widgets() {
  updating_ = true;
  source_buttons_[static_cast<int>(source_)]->setChecked(true);
  level_spin_->setRange(0, max_level());
  level_spin_->setValue(chosen_level_);
  level_spin_->setEnabled(has_task_ && source_ == PlanSource::kVapPlusChosenLevel);
  for (QRadioButton* b : source_buttons_) b->setEnabled(has_task_);
  updating_ = false;
}

void PlanView::update_summary() {
  if (!has_task_) {
    summary_->setText(tr("Load a task to compute its plans."));
    return;
  }
  const PlanChoice c = choice();
  const int k = max_level();
  try {
    const int level = autonomy_level(analysis_, c);
    const bool vap = c.source == PlanSource::kVapOperatorLevel;
    const planner::LevelPlan& l =
        vap ? analysis_.vap_levels[static_cast<std::size_t>(level)]
            : static_cast<const planner::LevelPlan&>(analysis_.vap_plus.levels[static_cast<std::size_t>(level)]);
    summary_->setText(tr("Runs <b>%1 level %2 of %3</b>: expected cost <b>%4</b>; autonomous: %5")
                          .arg(vap ? QStringLiteral("VAP") : QStringLiteral("VAP+"))
                          .arg(level)
                          .arg(k)
                          .arg(cost_with_unit(l.expected_cost, task_.cost_unit))
                          .arg(id_list(task_, l.autonomous)));
  } catch (const std::invalid_argument&) {
    summary_->setText(tr("No plan: every VAP+ level is infeasible."));
  }
}

void PlanView::rebuild_table() {
  table_->clear();
  if (!has_task_) {
    table_->setRowCount(0);
    table_->setColumnCount(0);
    table_note_->clear();
    return;
  }
  const auto& levels = analysis_.vap_plus.levels;
  const int columns = static_cast<int>(levels.size());
  const int subtasks = static_cast<int>(task_.subtasks.size());
  const int optimum = analysis_.vap_plus.optimal_level;
  table_->setColumnCount(columns);
  table_->setRowCount(subtasks + 1);

  QFont bold = table_->font();
  bold.setBold(true);
  for (int c = 0; c < columns; ++c) {
    auto* header = new QTableWidgetItem(c == optimum ? QStringLiteral("%1 *").arg(levels[c].level)
                                                     : QString::number(levels[c].level));
    if (c == optimum) {
      header->setFont(bold);
      header->setForeground(QColor(0x8d, 0x5b, 0x00));
      header->setToolTip(tr("Optimum: the level of least expected cost"));
    } else {
      header->setToolTip(tr("Level %1: %1 autonomous subtask(s)").arg(levels[c].level));
    }
    table_->setHorizontalHeaderItem(c, header);
  }
  for (int s = 0; s < subtasks; ++s) {
    const planner::Subtask& st = task_.subtasks[s];
    const QString full = st.switchable() ? subtask_label(st) : tr("%1 (fixed)").arg(subtask_label(st));
    // Long names are elided (the tooltip has them whole) so the chart keeps its room.
    auto* header = new QTableWidgetItem(QFontMetrics(table_->font()).elidedText(full, Qt::ElideRight, kNameWidth));
    header->setToolTip(tr("%1 (id %2)").arg(full, QString::fromStdString(st.id)));
    if (!st.switchable()) header->setForeground(kFixedText);
    table_->setVerticalHeaderItem(s, header);
    for (int c = 0; c < columns; ++c) {
      bool autonomous;
      if (st.switchable()) {
        const auto& a = levels[c].autonomous;
        autonomous = std::find(a.begin(), a.end(), s) != a.end();
      } else {
        autonomous = st.only_mode() == planner::Mode::Autonomous;
      }
      auto* item = new QTableWidgetItem(autonomous ? QStringLiteral("A") : QStringLiteral("M"));
      item->setTextAlignment(Qt::AlignCenter);
      const bool best = c == optimum;
      item->setBackground(autonomous ? (best ? kOptimalAutonomous : kAutonomousCell)
                                     : (best ? kOptimalManual : kManualCell));
      if (autonomous || best) item->setFont(bold);
      if (!st.switchable()) {
        item->setForeground(kFixedText);
        item->setToolTip(tr("%1: fixed, always %2").arg(subtask_label(st), planner::to_string(st.only_mode())));
      } else {
        item->setToolTip(tr("%1 at level %2: %3")
                             .arg(subtask_label(st))
                             .arg(levels[c].level)
                             .arg(autonomous ? tr("autonomous (robot)") : tr("manual (operator)")));
      }
      table_->setItem(s, c, item);
    }
  }
  auto* cost_header = new QTableWidgetItem(tr("Expected cost"));
  cost_header->setFont(bold);
  table_->setVerticalHeaderItem(subtasks, cost_header);
  for (int c = 0; c < columns; ++c) {
    auto* item = new QTableWidgetItem(cost_text(levels[c].expected_cost));
    item->setTextAlignment(Qt::AlignCenter);
    if (c == optimum) {
      item->setFont(bold);
      item->setBackground(kOptimalManual);
    }
    item->setToolTip(cost_with_unit(levels[c].expected_cost, task_.cost_unit));
    table_->setItem(subtasks, c, item);
  }
  table_->resizeColumnsToContents();

  QString note;
  if (optimum >= 0) {
    note +=
        tr("* Optimum: level %1, %2.").arg(optimum).arg(cost_with_unit(levels[optimum].expected_cost, task_.cost_unit));
  } else {
    note += tr("No optimum: every level is infeasible.");
  }
  if (!analysis_.vap_plus.convex) {
    note += tr(" Cost curve not convex (first fails at level %1).").arg(analysis_.vap_plus.convexity_fails_at);
  }
  table_note_->setText(note);
  fit_table();
}

// The table as tall as its rows and as wide as its columns (up to 2/3 of the
// view); the chart takes the rest.
void PlanView::fit_table() {
  int height = 2 * table_->frameWidth() + table_->horizontalHeader()->sizeHint().height();
  for (int r = 0; r < table_->rowCount(); ++r) height += table_->rowHeight(r);
  int needed = 2 * table_->frameWidth() + table_->verticalHeader()->sizeHint().width();
  for (int c = 0; c < table_->columnCount(); ++c) needed += table_->columnWidth(c);
  const int available = std::max(400, width() - 16);
  const int table_width = std::min(needed + 2, available * 2 / 3);
  if (table_width < needed + 2) height += table_->horizontalScrollBar()->sizeHint().height();
  table_->setFixedHeight(height);
  splitter_->setSizes({table_width, std::max(1, available - table_width - splitter_->handleWidth())});
}

void PlanView::resizeEvent(QResizeEvent* event) {
  QWidget::resizeEvent(event);
  if (has_task_) fit_table();
}

void PlanView::rebuild_chart() {
  auto* chart = new QChart();
  chart->setMargins(QMargins(4, 4, 4, 4));
  chart->setBackgroundRoundness(0);
  chart->legend()->setAlignment(Qt::AlignBottom);
  QFont legend_font = chart->legend()->font();
  legend_font.setPointSizeF(legend_font.pointSizeF() * 0.9);
  chart->legend()->setFont(legend_font);
  chart->setAnimationOptions(QChart::NoAnimation);
  QChart* old = chart_view_->chart();
  chart_view_->setChart(chart);
  delete old;

  if (!has_task_) {
    chart->setTitle(tr("Expected cost against autonomy level"));
    chart_note_->clear();
    return;
  }
  const int k = max_level();
  const QString unit = QString::fromStdString(task_.cost_unit);

  auto* vap = new QLineSeries();
  vap->setName(QStringLiteral("VAP"));
  vap->setPen(QPen(kVapColor, 2.0));
  vap->setPointsVisible(true);
  auto* vap_plus = new QLineSeries();
  vap_plus->setName(QStringLiteral("VAP+"));
  vap_plus->setPen(QPen(kVapPlusColor, 2.0));
  vap_plus->setPointsVisible(true);

  QStringList infeasible_vap, infeasible_plus;
  double lo = planner::kInfeasible, hi = -planner::kInfeasible;
  auto add = [&](QLineSeries* series, QStringList& skipped, const planner::LevelPlan& l) {
    if (std::isfinite(l.expected_cost)) {
      series->append(l.level, l.expected_cost);
      lo = std::min(lo, l.expected_cost);
      hi = std::max(hi, l.expected_cost);
    } else {
      skipped << QString::number(l.level);
    }
  };
  for (const auto& l : analysis_.vap_levels) add(vap, infeasible_vap, l);
  for (const auto& l : analysis_.vap_plus.levels) add(vap_plus, infeasible_plus, l);
  chart->addSeries(vap);
  chart->addSeries(vap_plus);

  auto* optimum = new QScatterSeries();
  optimum->setName(tr("VAP+ optimum"));
  optimum->setMarkerShape(QScatterSeries::MarkerShapeCircle);
  optimum->setMarkerSize(12.0);
  optimum->setColor(kVapPlusColor);
  optimum->setBorderColor(Qt::white);
  if (analysis_.vap_plus.optimal_level >= 0) {
    const auto& best = analysis_.vap_plus.levels[static_cast<std::size_t>(analysis_.vap_plus.optimal_level)];
    optimum->append(best.level, best.expected_cost);
  }
  chart->addSeries(optimum);

  QScatterSeries* exact = nullptr;
  if (analysis_.exact && std::isfinite(analysis_.exact->expected_cost)) {
    exact = new QScatterSeries();
    exact->setName(tr("Exact optimum"));
    exact->setMarkerShape(QScatterSeries::MarkerShapeRectangle);
    exact->setMarkerSize(18.0);
    exact->setColor(Qt::transparent);
    exact->setBorderColor(kExactColor);
    QPen pen(kExactColor, 2.5);
    exact->setPen(pen);
    exact->setBrush(Qt::NoBrush);
    exact->append(static_cast<double>(analysis_.exact->autonomous.size()), analysis_.exact->expected_cost);
    chart->addSeries(exact);
    lo = std::min(lo, analysis_.exact->expected_cost);
    hi = std::max(hi, analysis_.exact->expected_cost);
  }

  // The optima are explained in the note under the chart (a legend of four
  // entries does not fit a narrow chart).
  for (QLegendMarker* marker : chart->legend()->markers(optimum)) marker->setVisible(false);
  if (exact) {
    for (QLegendMarker* marker : chart->legend()->markers(exact)) marker->setVisible(false);
  }

  auto* x_axis = new QValueAxis();
  x_axis->setRange(0.0, std::max(1, k));
  x_axis->setTickCount(std::max(1, k) + 1);
  x_axis->setLabelFormat(QStringLiteral("%d"));
  x_axis->setTitleText(tr("Autonomy level"));
  auto* y_axis = new QValueAxis();
  if (lo > hi) {  // nothing feasible
    lo = 0.0;
    hi = 1.0;
  }
  const double span = std::max(hi - lo, std::max(1e-9, std::abs(hi) * 0.05));
  y_axis->setRange(std::max(0.0, lo - span * 0.1), hi + span * 0.1);
  y_axis->setTickCount(6);
  y_axis->applyNiceNumbers();
  y_axis->setLabelFormat(hi >= 100.0 ? QStringLiteral("%.0f") : QStringLiteral("%.1f"));
  y_axis->setTitleText(unit.isEmpty() ? tr("Expected cost") : tr("Expected cost (%1)").arg(unit));
  chart->addAxis(x_axis, Qt::AlignBottom);
  chart->addAxis(y_axis, Qt::AlignLeft);
  for (QAbstractSeries* series : chart->series()) {
    series->attachAxis(x_axis);
    series->attachAxis(y_axis);
  }

  QStringList notes;
  const QString dot = QStringLiteral("<span style=\"color:%1\">&#9679;</span> ").arg(kVapPlusColor.name());
  const QString square = QStringLiteral("<span style=\"color:%1\">&#9633;</span> ").arg(kExactColor.name());
  if (analysis_.vap_plus.optimal_level >= 0) {
    const auto& best = analysis_.vap_plus.levels[static_cast<std::size_t>(analysis_.vap_plus.optimal_level)];
    notes << dot + tr("VAP+ optimum: level %1, %2.")
                       .arg(best.level)
                       .arg(cost_with_unit(best.expected_cost, task_.cost_unit));
  } else {
    notes << tr("No VAP+ optimum: every level is infeasible.");
  }
  if (!analysis_.exact) {
    notes << tr("Exact optimum not computed (K > %1).").arg(kPlanViewExactLimit);
  } else if (!std::isfinite(analysis_.exact->expected_cost)) {
    notes << tr("Exact optimum: every plan is infeasible.");
  } else {
    notes << square + tr("Exact optimum: level %1, %2 (%3 plans).")
                          .arg(analysis_.exact->autonomous.size())
                          .arg(cost_with_unit(analysis_.exact->expected_cost, task_.cost_unit))
                          .arg(analysis_.exact->plans_evaluated);
  }
  if (!infeasible_vap.isEmpty())
    notes << tr("VAP infeasible at level %1 (not plotted).").arg(infeasible_vap.join(", "));
  if (!infeasible_plus.isEmpty()) {
    notes << tr("VAP+ infeasible at level %1 (not plotted).").arg(infeasible_plus.join(", "));
  }
  chart_note_->setText(notes.join(QStringLiteral("<br>")));
}

}  // namespace vap::ui
