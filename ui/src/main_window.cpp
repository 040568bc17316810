#include "ui/main_window.hpp"

#include <QApplication>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QPushButton>
#include <QScrollArea>
#include <QShortcut>
#include <QSplitter>
#include <QTabWidget>
#include <QVBoxLayout>
#include <functional>

#include "ui/autonomy_panel.hpp"
#include "ui/camera_hud.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/key_filter.hpp"
#include "ui/plan_view.hpp"
#include "ui/status_panel.hpp"
#include "ui/task_strip.hpp"

namespace vap::ui {
namespace {

// A tab page that scrolls instead of forcing its height on the window: the
// whole station, trial strip included, must fit a 1920x1080 screen.
QScrollArea* scrolled(QWidget* content) {
  auto* area = new QScrollArea;
  area->setWidget(content);
  area->setWidgetResizable(true);
  area->setFrameShape(QFrame::NoFrame);
  return area;
}

QGroupBox* boxed(const QString& title, QWidget* content) {
  auto* box = new QGroupBox(title);
  auto* layout = new QVBoxLayout(box);
  layout->setContentsMargins(6, 6, 6, 6);
  layout->addWidget(content);
  return box;
}

}  // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle(tr("VAP operator station"));
  hud_ = new CameraHud;
  autonomy_ = new AutonomyPanel;
  plan_ = new PlanView;
  status_ = new StatusPanel;
  experimenter_ = new ExperimenterPanel;
  strip_ = new TaskStrip;

  auto* right = new QSplitter(Qt::Vertical);
  right->addWidget(boxed(tr("Autonomy level (VAP)"), autonomy_));
  right->addWidget(boxed(tr("Plan (VAP+)"), plan_));
  // Status and the experimenter's panel share the bottom: an operator
  // watches the first, an experimenter works in the second.
  bottom_tabs_ = new QTabWidget;
  bottom_tabs_->addTab(scrolled(status_), tr("Status"));
  bottom_tabs_->addTab(scrolled(experimenter_), tr("Experiment"));
  bottom_tabs_->setFocusPolicy(Qt::NoFocus);
  right->addWidget(bottom_tabs_);
  right->setStretchFactor(0, 2);
  right->setStretchFactor(1, 4);
  right->setStretchFactor(2, 1);

  auto* top = new QSplitter(Qt::Horizontal);
  top->addWidget(hud_);
  top->addWidget(right);
  top->setStretchFactor(0, 1);
  top->setStretchFactor(1, 1);

  auto* central = new QWidget;
  auto* layout = new QVBoxLayout(central);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addWidget(top, 1);
  layout->addWidget(boxed(tr("Trial"), strip_));
  setCentralWidget(central);
  resize(1820, 1000);  // a 1920x1080 screen minus the desktop's bars

  connect(status_, &StatusPanel::estop_requested, this, &MainWindow::estop_requested);
  connect(status_, &StatusPanel::estop_reset_requested, this, &MainWindow::estop_reset_requested);

  connect(strip_, &TaskStrip::resume_requested, this, &MainWindow::resume_requested);

  keys_ = new KeyFilter(this);
  qApp->installEventFilter(keys_);
  connect(keys_, &KeyFilter::estop_pressed, this, &MainWindow::estop_requested);
  connect(keys_, &KeyFilter::start_pressed, this, [this] { strip_->start_button()->click(); });
  connect(keys_, &KeyFilter::resume_pressed, this, &MainWindow::resume_requested);
  connect(keys_, &KeyFilter::drive_key, this, &MainWindow::drive_key);
  connect(keys_, &KeyFilter::window_focus_changed, this, &MainWindow::window_focus_changed);

  add_shortcut(QKeySequence(Qt::CTRL | Qt::Key_R), [this] { emit estop_reset_requested(); });
  add_shortcut(Qt::Key_Escape, [this] { strip_->abort_button()->click(); });
  add_shortcut(Qt::Key_S, [this] { strip_->success_button()->click(); });
  add_shortcut(Qt::Key_E, [this] { strip_->soft_error_button()->click(); });
  add_shortcut(Qt::Key_F, [this] { strip_->hard_fault_button()->click(); });
  add_shortcut(Qt::Key_B, [this] { emit next_branch_requested(); });
  add_shortcut(Qt::Key_Plus, [this] { autonomy_->set_level(autonomy_->level() + 1); });
  add_shortcut(Qt::Key_Equal, [this] { autonomy_->set_level(autonomy_->level() + 1); });  // + without Shift
  add_shortcut(Qt::Key_Minus, [this] { autonomy_->set_level(autonomy_->level() - 1); });
  add_shortcut(Qt::Key_1, [this] { plan_->set_choice({PlanSource::kVapOperatorLevel, autonomy_->level()}); });
  add_shortcut(Qt::Key_2, [this] { plan_->set_choice({PlanSource::kVapPlusOptimal, plan_->choice().level}); });
  add_shortcut(Qt::Key_3, [this] { plan_->set_choice({PlanSource::kVapPlusChosenLevel, plan_->choice().level}); });
}

MainWindow::~MainWindow() { qApp->removeEventFilter(keys_); }

bool MainWindow::station_focused() const { return keys_->focused(); }

void MainWindow::add_shortcut(const QKeySequence& keys, const std::function<void()>& action) {
  auto* shortcut = new QShortcut(keys, this);
  shortcut->setContext(Qt::WindowShortcut);
  connect(shortcut, &QShortcut::activated, this, action);
}

}  // namespace vap::ui
