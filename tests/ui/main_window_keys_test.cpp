// MainWindow's keyboard (ui/key_filter.hpp): the e-stop key works with focus
// in every widget the window has, on every tab and inside the window's modal
// dialogs; Return starts a trial only outside text fields; the drive keys and
// R reach their signals only when the operator is not typing.
#include <gtest/gtest.h>

#include <QAbstractSlider>
#include <QAbstractSpinBox>
#include <QApplication>
#include <QComboBox>
#include <QFileDialog>
#include <QLineEdit>
#include <QMessageBox>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>
#include <QSpinBox>
#include <QStackedWidget>
#include <QTabWidget>
#include <QTest>
#include <QTextEdit>
#include <QTimer>
#include <functional>
#include <vector>

#include "ui/autonomy_panel.hpp"
#include "ui/camera_hud.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/key_filter.hpp"
#include "ui/main_window.hpp"
#include "ui/plan_view.hpp"
#include "ui/task_strip.hpp"

using vap::ui::KeyFilter;
using vap::ui::MainWindow;

namespace {

// Widgets a value can be typed or chosen in: all of them are tested, whatever
// their focus policy, together with every other widget that takes focus.
bool is_editable_kind(const QWidget* w) {
  return qobject_cast<const QLineEdit*>(w) || qobject_cast<const QAbstractSpinBox*>(w) ||
         qobject_cast<const QTextEdit*>(w) || qobject_cast<const QPlainTextEdit*>(w) ||
         qobject_cast<const QComboBox*>(w) || qobject_cast<const QAbstractSlider*>(w);
}

// Every widget of the window (not of its popups) that can hold the focus; a
// widget whose focus goes to a proxy (a spin box's line edit) is its proxy.
std::vector<QWidget*> focus_candidates(QWidget& window) {
  std::vector<QWidget*> out;
  for (QWidget* w : window.findChildren<QWidget*>()) {
    if (w->window() != &window || w->focusProxy() != nullptr) continue;
    if (w->focusPolicy() != Qt::NoFocus || is_editable_kind(w)) out.push_back(w);
  }
  return out;
}

// Makes `w` reachable: its tab or stacked page current, it and its parents
// enabled, and shown if it is an editable kind hidden by its panel (the
// branch box with fewer than two branches). False: the user cannot reach it.
bool reveal(QWidget* w, QWidget& window) {
  for (QWidget* a = w; a != &window; a = a->parentWidget()) {
    a->setEnabled(true);
    if (auto* stack = qobject_cast<QStackedWidget*>(a->parentWidget())) {
      if (auto* tabs = qobject_cast<QTabWidget*>(stack->parentWidget()))
        tabs->setCurrentWidget(a);
      else
        stack->setCurrentWidget(a);
    }
  }
  if (!w->isVisibleTo(&window) && is_editable_kind(w)) w->show();
  return w->isVisibleTo(&window);
}

std::string describe(const QWidget* w) {
  return std::string(w->metaObject()->className()) + " '" + w->objectName().toStdString() + "'";
}

struct MainWindowKeys : ::testing::Test {
  MainWindow window;
  void SetUp() override {
    window.resize(1400, 900);
    window.show();
    ASSERT_TRUE(QTest::qWaitForWindowActive(&window));
  }
  // Runs `dialog`'s exec() and, while it runs, `inside` (then closes it).
  static void while_modal(QDialog& dialog, const std::function<void()>& inside) {
    bool ran = false;
    QTimer::singleShot(0, &dialog, [&] {
      inside();
      ran = true;
      dialog.done(0);
    });
    dialog.exec();
    EXPECT_TRUE(ran);
  }
};

TEST_F(MainWindowKeys, SpaceEngagesTheEstopOnceWithFocusInEveryWidget) {
  QSignalSpy estop(&window, &MainWindow::estop_requested);
  const std::vector<QWidget*> widgets = focus_candidates(window);
  int tested = 0;
  std::vector<QWidget*> typed_in;
  for (QWidget* w : widgets) {
    if (!reveal(w, window)) continue;
    w->setFocus(Qt::TabFocusReason);
    QApplication::processEvents();
    ASSERT_EQ(QApplication::focusWidget(), w) << describe(w);
    estop.clear();
    QTest::keyClick(w, Qt::Key_Space);
    EXPECT_EQ(estop.count(), 1) << "focus in " << describe(w);
    ++tested;
    if (KeyFilter::is_text_editing(w)) typed_in.push_back(w);
  }
  // The panels' own editable widgets are among them.
  auto listed = [&](const QWidget* w) { return std::find(widgets.begin(), widgets.end(), w) != widgets.end(); };
  EXPECT_TRUE(listed(window.experimenter()->note_edit()));
  EXPECT_TRUE(listed(window.experimenter()->subject_edit()));
  EXPECT_TRUE(listed(window.plan()->level_spin_box()));
  EXPECT_TRUE(listed(window.autonomy()->slider()));
  EXPECT_TRUE(listed(window.strip()->branch_box()));
  EXPECT_TRUE(listed(window.hud()));
  EXPECT_GE(tested, 10);
  RecordProperty("widgets_tested", tested);
  // In a text field the space is typed as well.
  EXPECT_EQ(window.experimenter()->note_edit()->text(), " ");
  EXPECT_GE(typed_in.size(), 5u);  // four line edits and the level spin box
}

TEST_F(MainWindowKeys, SpaceEngagesTheEstopOnEveryTabWithNoFocus) {
  QSignalSpy estop(&window, &MainWindow::estop_requested);
  for (int i = 0; i < window.bottom_tabs()->count(); ++i) {
    window.bottom_tabs()->setCurrentIndex(i);
    if (QWidget* f = QApplication::focusWidget()) f->clearFocus();
    estop.clear();
    QTest::keyClick(&window, Qt::Key_Space);
    EXPECT_EQ(estop.count(), 1) << "tab " << i;
  }
}

TEST_F(MainWindowKeys, SpaceEngagesTheEstopInsideAModalMessageBox) {
  QSignalSpy estop(&window, &MainWindow::estop_requested);
  QMessageBox box(QMessageBox::Question, "Close session", "A trial is running. Close the session anyway?",
                  QMessageBox::Yes | QMessageBox::No, window.experimenter());
  box.setDefaultButton(QMessageBox::Yes);
  bool still_open = false;
  while_modal(box, [&] {
    QWidget* focus = box.focusWidget() != nullptr ? box.focusWidget() : &box;
    QTest::keyClick(focus, Qt::Key_Space);
    still_open = box.isVisible();  // Space did not also press the focused button
  });
  EXPECT_EQ(estop.count(), 1);
  EXPECT_TRUE(still_open);
}

TEST_F(MainWindowKeys, SpaceEngagesTheEstopInAFileDialogsNameField) {
  QSignalSpy estop(&window, &MainWindow::estop_requested);
  QFileDialog dialog(window.plan(), "Save task", QDir::tempPath());
  dialog.setOption(QFileDialog::DontUseNativeDialog);
  QString typed;
  while_modal(dialog, [&] {
    auto* name = dialog.findChild<QLineEdit*>("fileNameEdit");
    ASSERT_NE(name, nullptr);
    name->setFocus();
    QTest::keyClicks(name, "a b");
    typed = name->text();
  });
  EXPECT_EQ(estop.count(), 1);
  EXPECT_EQ(typed, "a b");
}

TEST_F(MainWindowKeys, ReturnStartsATrialOnlyOutsideTextFields) {
  QSignalSpy strip_start(window.strip(), &vap::ui::TaskStrip::start_requested);
  QSignalSpy panel_start(window.experimenter(), &vap::ui::ExperimenterPanel::start_trial_requested);
  QSignalSpy note(window.experimenter(), &vap::ui::ExperimenterPanel::note_requested);
  window.bottom_tabs()->setCurrentWidget(window.experimenter());
  QLineEdit* notes = window.experimenter()->note_edit();
  notes->setFocus();
  QTest::keyClicks(notes, "gripper slipped");
  QTest::keyClick(notes, Qt::Key_Return);
  QTest::keyClick(notes, Qt::Key_Enter);
  EXPECT_EQ(strip_start.count(), 0);
  EXPECT_EQ(panel_start.count(), 0);
  EXPECT_EQ(note.count(), 1);  // Return belongs to the field: it adds the note

  window.hud()->setFocus();
  QTest::keyClick(window.hud(), Qt::Key_Return);
  EXPECT_EQ(strip_start.count(), 1);
  window.autonomy()->slider()->setFocus();
  QTest::keyClick(window.autonomy()->slider(), Qt::Key_Enter, Qt::KeypadModifier);
  EXPECT_EQ(strip_start.count(), 2);
}

TEST_F(MainWindowKeys, DriveKeysReportPressAndReleaseButNotWhileTyping) {
  QSignalSpy drive(&window, &MainWindow::drive_key);
  window.hud()->setFocus();
  const QString letters = QString::fromLatin1(KeyFilter::kDriveKeys);
  ASSERT_EQ(letters, "IJKLUOMGT");
  for (const QChar c : letters) {
    drive.clear();
    const auto key = static_cast<Qt::Key>(Qt::Key_A + (c.unicode() - 'A'));
    QTest::keyPress(window.hud(), key);
    QTest::keyRelease(window.hud(), key);
    ASSERT_EQ(drive.count(), 2) << c.toLatin1();
    EXPECT_EQ(drive.at(0).at(0).value<char>(), c.toLatin1());
    EXPECT_TRUE(drive.at(0).at(1).toBool());
    EXPECT_EQ(drive.at(1).at(0).value<char>(), c.toLatin1());
    EXPECT_FALSE(drive.at(1).at(1).toBool());
  }
  // Auto-repeat does nothing.
  drive.clear();
  QKeyEvent repeat(QEvent::KeyPress, Qt::Key_I, Qt::NoModifier, "i", true);
  QApplication::sendEvent(window.hud(), &repeat);
  EXPECT_EQ(drive.count(), 0);

  // Typing in a line edit: letters go to the text, not to the robot.
  QLineEdit* subject = window.experimenter()->subject_edit();
  window.bottom_tabs()->setCurrentWidget(window.experimenter());
  subject->setFocus();
  QTest::keyClicks(subject, "ijklm");
  EXPECT_EQ(drive.count(), 0);
  EXPECT_EQ(subject->text(), "ijklm");

  // A key pressed while driving is released even if focus moved to a field.
  window.hud()->setFocus();
  QTest::keyPress(window.hud(), Qt::Key_K);
  subject->setFocus();
  QTest::keyRelease(subject, Qt::Key_K);
  ASSERT_EQ(drive.count(), 2);
  EXPECT_FALSE(drive.at(1).at(1).toBool());
  EXPECT_EQ(subject->text(), "ijklm");
}

TEST_F(MainWindowKeys, RResumesAndCtrlRStillResets) {
  QSignalSpy resume(&window, &MainWindow::resume_requested);
  QSignalSpy reset(&window, &MainWindow::estop_reset_requested);
  window.hud()->setFocus();
  QTest::keyClick(window.hud(), Qt::Key_R);
  EXPECT_EQ(resume.count(), 1);
  QTest::keyClick(window.hud(), Qt::Key_R, Qt::ControlModifier);
  EXPECT_EQ(reset.count(), 1);
  EXPECT_EQ(resume.count(), 1);
  QLineEdit* notes = window.experimenter()->note_edit();
  window.bottom_tabs()->setCurrentWidget(window.experimenter());
  notes->setFocus();
  QTest::keyClick(notes, Qt::Key_R);
  EXPECT_EQ(resume.count(), 1);
  EXPECT_EQ(notes->text(), "r");
  // The task strip's Resume button too.
  vap::ui::TrialProgress paused;
  paused.trial = 1;
  paused.running = true;
  paused.paused = true;
  paused.pause_reason = "E-STOP";
  window.strip()->set_progress(paused);
  QTest::mouseClick(window.strip()->resume_button(), Qt::LeftButton);
  EXPECT_EQ(resume.count(), 2);
}

TEST_F(MainWindowKeys, LosingActivationIsReportedAndReleasesHeldKeys) {
  QSignalSpy focus(&window, &MainWindow::window_focus_changed);
  QSignalSpy drive(&window, &MainWindow::drive_key);
  window.hud()->setFocus();
  QTest::keyPress(window.hud(), Qt::Key_J);
  ASSERT_EQ(drive.count(), 1);
  QWidget other;
  other.show();
  other.activateWindow();
  ASSERT_TRUE(QTest::qWaitForWindowActive(&other));
  ASSERT_FALSE(focus.isEmpty());
  EXPECT_FALSE(focus.last().at(0).toBool());
  EXPECT_FALSE(window.station_focused());
  ASSERT_EQ(drive.count(), 2);  // J released: it must not stay held
  EXPECT_FALSE(drive.at(1).at(1).toBool());
  window.activateWindow();
  ASSERT_TRUE(QTest::qWaitForWindowActive(&window));
  EXPECT_TRUE(focus.last().at(0).toBool());
  EXPECT_TRUE(window.station_focused());
}

}  // namespace

// The whole station, trial strip included, fits a 1920x1080 screen minus the
// desktop's bars (seen: a taller Experiment tab pushed the strip off screen).
TEST(MainWindowLayout, FitsA1080pScreenWithTheTrialStripVisible) {
  MainWindow window;
  window.show();
  EXPECT_LE(window.minimumSizeHint().height(), 1000);
  EXPECT_LE(window.minimumSizeHint().width(), 1920);
  EXPECT_LE(window.height(), 1000);
  const QPoint strip_bottom = window.strip()->mapTo(&window, QPoint(0, window.strip()->height()));
  EXPECT_LE(strip_bottom.y(), window.height());
}
