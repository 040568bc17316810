#include "ui/autonomy_panel.hpp"

#include <QFont>
#include <QFontMetrics>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QListWidget>
#include <QPaintEvent>
#include <QPainter>
#include <QSlider>
#include <QStyle>
#include <QStyleOptionSlider>
#include <QTableWidget>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "ui/plan_view.hpp"

namespace vap::ui {

// Level numbers under the slider's tick marks, placed where the style puts
// the handle for each value.
class SliderTickLabels : public QWidget {
 public:
  SliderTickLabels(QSlider* slider, QWidget* parent) : QWidget(parent), slider_(slider) {
    setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Fixed);
  }
  QSize sizeHint() const override { return {100, fontMetrics().height() + 2}; }
  QSize minimumSizeHint() const override { return sizeHint(); }

 protected:
  void paintEvent(QPaintEvent*) override {
    QPainter painter(this);
    painter.setPen(palette().color(QPalette::WindowText));
    QStyleOptionSlider option;
    option.initFrom(slider_);
    option.orientation = slider_->orientation();
    option.minimum = slider_->minimum();
    option.maximum = slider_->maximum();
    option.tickPosition = slider_->tickPosition();
    option.tickInterval = slider_->tickInterval();
    option.sliderPosition = slider_->minimum();
    option.sliderValue = slider_->minimum();
    option.singleStep = slider_->singleStep();
    option.pageStep = slider_->pageStep();
    option.subControls = QStyle::SC_SliderGroove | QStyle::SC_SliderHandle;
    const QRect groove = slider_->style()->subControlRect(QStyle::CC_Slider, &option, QStyle::SC_SliderGroove, slider_);
    const QRect handle = slider_->style()->subControlRect(QStyle::CC_Slider, &option, QStyle::SC_SliderHandle, slider_);
    const int origin = mapFromGlobal(slider_->mapToGlobal(QPoint(groove.x(), 0))).x();
    const int span = groove.width() - handle.width();
    const QFontMetrics metrics(font());
    for (int v = slider_->minimum(); v <= slider_->maximum(); ++v) {
      const int x = origin + handle.width() / 2 +
                    QStyle::sliderPositionFromValue(slider_->minimum(), slider_->maximum(), v, std::max(0, span));
      const QString text = QString::number(v);
      QFont f = font();
      f.setBold(v == slider_->value());
      painter.setFont(f);
      const int w = QFontMetrics(f).horizontalAdvance(text);
      painter.drawText(QRect(x - w, 0, 2 * w, height()), Qt::AlignCenter, text);
    }
  }

 private:
  QSlider* slider_;
};

namespace {

const QColor kAutonomousRow(0xc8, 0xe6, 0xc9);
const QColor kCurrentLevel(0xd6, 0xe4, 0xf5);

QString subtask_label(const planner::Subtask& s) { return QString::fromStdString(s.name.empty() ? s.id : s.name); }

QString p_text(const std::optional<planner::Module>& m) {
  return m ? QString::number(m->p, 'f', 2) : QStringLiteral("-");
}

}  // namespace

AutonomyPanel::AutonomyPanel(QWidget* parent) : QWidget(parent) {
  auto* outer = new QVBoxLayout(this);
  outer->setContentsMargins(8, 8, 8, 8);
  outer->setSpacing(6);

  title_ = new QLabel(tr("<b>Autonomy level (VAP)</b> — level = number of subtasks the robot runs"), this);
  title_->setWordWrap(true);
  outer->addWidget(title_);

  auto* columns = new QHBoxLayout();
  columns->setSpacing(12);
  outer->addLayout(columns, 1);

  // Left: level, expected cost, slider, what each level hands to the robot.
  auto* left = new QVBoxLayout();
  left->setSpacing(4);
  auto* readout = new QHBoxLayout();
  level_label_ = new QLabel(this);
  level_label_->setObjectName(QStringLiteral("levelReadout"));
  QFont big = level_label_->font();
  big.setBold(true);
  big.setPointSizeF(big.pointSizeF() * 1.4);
  level_label_->setFont(big);
  cost_label_ = new QLabel(this);
  cost_label_->setObjectName(QStringLiteral("expectedCost"));
  cost_label_->setFont(big);
  cost_label_->setAlignment(Qt::AlignRight | Qt::AlignVCenter);
  cost_label_->setToolTip(tr("Expected cost of the current VAP level"));
  readout->addWidget(level_label_);
  readout->addStretch(1);
  readout->addWidget(cost_label_);
  left->addLayout(readout);

  slider_ = new QSlider(Qt::Horizontal, this);
  slider_->setObjectName(QStringLiteral("levelSlider"));
  slider_->setRange(0, 0);
  slider_->setSingleStep(1);
  slider_->setPageStep(1);
  slider_->setTickInterval(1);
  slider_->setTickPosition(QSlider::TicksBelow);
  slider_->setFocusPolicy(Qt::StrongFocus);
  slider_->setToolTip(tr("Autonomy level: arrow keys or Page Up/Down change it"));
  slider_->setAccessibleName(tr("Autonomy level"));
  left->addWidget(slider_);
  ticks_ = new SliderTickLabels(slider_, this);
  left->addWidget(ticks_);
  auto* ends = new QHBoxLayout();
  auto* manual_end = new QLabel(tr("all manual"), this);
  auto* auto_end = new QLabel(tr("all autonomous"), this);
  auto_end->setAlignment(Qt::AlignRight);
  QPalette dim = manual_end->palette();
  dim.setColor(QPalette::WindowText, QColor(0x61, 0x61, 0x61));
  manual_end->setPalette(dim);
  auto_end->setPalette(dim);
  ends->addWidget(manual_end);
  ends->addStretch(1);
  ends->addWidget(auto_end);
  left->addLayout(ends);

  auto* hands = new QLabel(tr("What each level hands to the robot:"), this);
  left->addWidget(hands);
  levels_ = new QListWidget(this);
  levels_->setObjectName(QStringLiteral("levelList"));
  levels_->setFocusPolicy(Qt::NoFocus);
  levels_->setSelectionMode(QAbstractItemView::NoSelection);
  levels_->setUniformItemSizes(true);
  levels_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  levels_->setTextElideMode(Qt::ElideRight);
  levels_->setSpacing(1);
  levels_->setToolTip(tr("Click a level to select it"));
  left->addWidget(levels_);
  left->addStretch(1);
  columns->addLayout(left, 1);

  // Right: the VAP ranking.
  auto* right = new QVBoxLayout();
  right->setSpacing(4);
  auto* ranking_title = new QLabel(tr("VAP ranking (by autonomous success probability)"), this);
  right->addWidget(ranking_title);
  ranking_ = new QTableWidget(this);
  ranking_->setObjectName(QStringLiteral("rankingTable"));
  ranking_->setColumnCount(5);
  ranking_->setHorizontalHeaderLabels({tr("Rank"), tr("Subtask"), tr("Auto p"), tr("Manual p"), tr("Mode")});
  ranking_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  ranking_->setSelectionMode(QAbstractItemView::NoSelection);
  ranking_->setFocusPolicy(Qt::NoFocus);
  ranking_->verticalHeader()->setVisible(false);
  ranking_->verticalHeader()->setDefaultSectionSize(24);
  ranking_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  ranking_->horizontalHeader()->setSectionResizeMode(1, QHeaderView::Stretch);
  ranking_->horizontalHeader()->setHighlightSections(false);
  ranking_->setWordWrap(false);
  right->addWidget(ranking_);
  right->addStretch(1);
  columns->addLayout(right, 1);

  note_ = new QLabel(tr("A new level takes effect at the next subtask boundary; the running subtask keeps its mode."),
                     this);
  note_->setObjectName(QStringLiteral("levelNote"));
  note_->setWordWrap(true);
  QFont italic = note_->font();
  italic.setItalic(true);
  note_->setFont(italic);
  outer->addWidget(note_);

  connect(slider_, &QSlider::valueChanged, this, [this](int value) {
    update_level(value);
    emit level_changed(value);
  });
  connect(levels_, &QListWidget::itemClicked, this, [this](QListWidgetItem* item) { set_level(levels_->row(item)); });

  rebuild();
}

AutonomyPanel::~AutonomyPanel() = default;

int AutonomyPanel::level() const { return slider_->value(); }
int AutonomyPanel::max_level() const { return has_task_ ? static_cast<int>(analysis_.vap_ranking.size()) : 0; }

void AutonomyPanel::set_level(int level) { slider_->setValue(std::clamp(level, 0, max_level())); }

void AutonomyPanel::set_task(const planner::Task& task, const planner::Analysis& analysis) {
  task_ = task;
  analysis_ = analysis;
  has_task_ = true;
  rebuild();
}

QString AutonomyPanel::level_label(int level) const {
  const int k = max_level();
  if (!has_task_ || level < 0 || level > k) return {};
  if (level == 0) return k == 0 ? tr("0: all manual (nothing to switch)") : tr("0: all manual");
  const planner::Subtask& s = task_.subtasks[analysis_.vap_ranking[static_cast<std::size_t>(level - 1)]];
  const QString added = tr("%1 (p=%2)").arg(subtask_label(s), p_text(s.module(planner::Mode::Autonomous)));
  if (level == k)
    return tr("%1: all autonomous (+ %2, p=%3)")
        .arg(level)
        .arg(subtask_label(s), p_text(s.module(planner::Mode::Autonomous)));
  return tr("%1: + %2").arg(level).arg(added);
}

QString AutonomyPanel::level_text() const { return level_label_->text(); }
QString AutonomyPanel::expected_cost_text() const { return cost_label_->text(); }

void AutonomyPanel::rebuild() {
  const int k = max_level();
  levels_->clear();
  ranking_->setRowCount(0);
  const int before = slider_->value();
  {
    const QSignalBlocker block(slider_);  // a clamp is reported once, below
    slider_->setRange(0, k);
    slider_->setEnabled(has_task_ && k > 0);
  }
  if (!has_task_) {
    level_label_->setText(tr("No task"));
    cost_label_->clear();
    emphasised_ = -1;
    ticks_->update();
    return;
  }
  for (int l = 0; l <= k; ++l) {
    auto* item = new QListWidgetItem(level_label(l), levels_);
    const auto& plan = analysis_.vap_levels[static_cast<std::size_t>(l)];
    item->setToolTip(
        tr("%1\nExpected cost %2").arg(level_label(l), cost_with_unit(plan.expected_cost, task_.cost_unit)));
  }
  // Both lists as tall as their rows (up to a limit, then they scroll).
  int list_height = 2 * levels_->frameWidth();
  for (int l = 0; l <= k; ++l) list_height += levels_->sizeHintForRow(l) + 2 * levels_->spacing();
  levels_->setFixedHeight(std::min(list_height, 320));
  ranking_->setRowCount(k);
  for (int r = 0; r < k; ++r) {
    const planner::Subtask& s = task_.subtasks[analysis_.vap_ranking[static_cast<std::size_t>(r)]];
    const QString texts[4] = {QString::number(r + 1), subtask_label(s), p_text(s.module(planner::Mode::Autonomous)),
                              p_text(s.module(planner::Mode::Manual))};
    for (int c = 0; c < 4; ++c) {
      auto* item = new QTableWidgetItem(texts[c]);
      item->setTextAlignment(c == 1 ? Qt::AlignLeft | Qt::AlignVCenter : Qt::AlignCenter);
      if (c == 1) item->setToolTip(QString::fromStdString(s.id));
      ranking_->setItem(r, c, item);
    }
    auto* mode = new QTableWidgetItem();
    mode->setTextAlignment(Qt::AlignCenter);
    ranking_->setItem(r, 4, mode);
  }
  int table_height = 2 * ranking_->frameWidth() + ranking_->horizontalHeader()->sizeHint().height();
  for (int r = 0; r < k; ++r) table_height += ranking_->rowHeight(r);
  ranking_->setFixedHeight(std::min(table_height, 360));
  update_level(slider_->value());
  if (slider_->value() != before) emit level_changed(slider_->value());
}

void AutonomyPanel::update_level(int level) {
  ticks_->update();
  if (!has_task_) return;
  const int k = max_level();
  level_label_->setText(tr("Level %1 of %2").arg(level).arg(k));
  const auto& plan = analysis_.vap_levels[static_cast<std::size_t>(level)];
  cost_label_->setText(tr("E = %1").arg(cost_with_unit(plan.expected_cost, task_.cost_unit)));
  QPalette palette = cost_label_->palette();
  palette.setColor(QPalette::WindowText, std::isfinite(plan.expected_cost) ? this->palette().color(QPalette::WindowText)
                                                                           : QColor(0xb7, 0x1c, 0x1c));
  cost_label_->setPalette(palette);

  QFont normal = levels_->font();
  QFont bold = normal;
  bold.setBold(true);
  for (int l = 0; l < levels_->count(); ++l) {
    QListWidgetItem* item = levels_->item(l);
    item->setFont(l == level ? bold : normal);
    item->setBackground(l == level ? QBrush(kCurrentLevel) : QBrush());
  }
  emphasised_ = level;
  levels_->scrollToItem(levels_->item(level));

  for (int r = 0; r < ranking_->rowCount(); ++r) {
    const bool autonomous = r < level;  // thesis alg. 2.1: rank < A_L runs autonomously (docs/task-files.md §6)
    for (int c = 0; c < ranking_->columnCount(); ++c) {
      QTableWidgetItem* item = ranking_->item(r, c);
      item->setBackground(autonomous ? QBrush(kAutonomousRow) : QBrush());
      item->setFont(autonomous && c == 4 ? bold : normal);
    }
    ranking_->item(r, 4)->setText(autonomous ? QStringLiteral("A") : QStringLiteral("M"));
    ranking_->item(r, 4)->setToolTip(autonomous ? tr("autonomous (robot) at this level")
                                                : tr("manual (operator) at this level"));
  }
}

}  // namespace vap::ui
