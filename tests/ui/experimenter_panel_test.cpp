// The experimenter panel: what it emits and shows,
// and the guards on the data (a confirmation before closing mid-trial, going
// on without recording only when the experimenter says so).
#include "ui/experimenter_panel.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QLineEdit>
#include <QMessageBox>
#include <QPushButton>
#include <QSignalSpy>
#include <QTableWidget>
#include <QTest>
#include <QTimer>

using vap::ui::ExperimenterPanel;

TEST(ExperimenterPanel, OpenEmitsTheFormAndNotesGoOutWhole) {
  ExperimenterPanel panel;
  panel.show();
  QSignalSpy open(&panel, &ExperimenterPanel::open_session_requested);
  QSignalSpy note(&panel, &ExperimenterPanel::note_requested);
  QTest::keyClicks(panel.subject_edit(), " s07 ");
  QTest::keyClicks(panel.condition_edit(), "cluttered");
  QTest::keyClicks(panel.folder_edit(), "/tmp/s07");
  QTest::mouseClick(panel.open_button(), Qt::LeftButton);
  ASSERT_EQ(open.count(), 1);
  const auto form = open.takeFirst().at(0).value<vap::ui::SessionForm>();
  EXPECT_EQ(form.subject, "s07");  // trimmed
  EXPECT_EQ(form.condition, "cluttered");
  EXPECT_EQ(form.folder, "/tmp/s07");

  vap::ui::SessionSummary recording;
  recording.recording = true;
  recording.status = "recording to /tmp/s07";
  panel.set_summary(recording);
  EXPECT_FALSE(panel.subject_edit()->isEnabled());  // no change of subject mid-session
  EXPECT_FALSE(panel.open_button()->isEnabled());
  EXPECT_TRUE(panel.close_button()->isEnabled());
  QTest::keyClicks(panel.note_edit(), "gripper slipped");
  QTest::keyClick(panel.note_edit(), Qt::Key_Return);
  ASSERT_EQ(note.count(), 1);
  EXPECT_EQ(note.takeFirst().at(0).toString(), "gripper slipped");
  EXPECT_TRUE(panel.note_edit()->text().isEmpty());
  QTest::keyClick(panel.note_edit(), Qt::Key_Return);  // empty: nothing
  EXPECT_EQ(note.count(), 0);
}

TEST(ExperimenterPanel, TrialControlsFollowTheClockAndTheSummaryShowsEstimates) {
  ExperimenterPanel panel;
  QSignalSpy stop(&panel, &ExperimenterPanel::stop_trial_requested);
  QSignalSpy start(&panel, &ExperimenterPanel::start_trial_requested);
  panel.set_clock({3, true, 65.4});
  EXPECT_EQ(panel.clock_text(), "Trial 3  1:05");
  EXPECT_FALSE(panel.start_button()->isEnabled());
  EXPECT_TRUE(panel.stop_button()->isEnabled());
  QTest::mouseClick(panel.stop_button(), Qt::LeftButton);
  EXPECT_EQ(stop.count(), 1);
  panel.set_clock({3, false, 70.0});
  EXPECT_EQ(panel.clock_text(), "Trial 3  1:10  (ended)");
  EXPECT_FALSE(panel.hard_fault_button()->isEnabled());
  QTest::mouseClick(panel.start_button(), Qt::LeftButton);
  EXPECT_EQ(start.count(), 1);

  vap::ui::SessionSummary s;
  s.recording = true;
  s.trials = 4;
  s.successes = 3;
  s.mean_duration_s = 6.16;
  s.estimates.push_back({"xy", "autonomous", 5, 0.8, 0.376, 0.964, 0.882, 0.499});
  panel.set_summary(s);
  EXPECT_EQ(panel.summary_text(), "4 trials, 3 succeeded, mean duration 6.2 s");
  ASSERT_EQ(panel.estimates_table()->rowCount(), 1);
  EXPECT_EQ(panel.estimates_table()->item(0, 3)->text(), "0.80 [0.38, 0.96]");
  EXPECT_EQ(panel.estimates_table()->item(0, 4)->text(), "0.88 ± 0.50");
}

namespace {

// Answers the next modal question with `answer` from a timer while its exec()
// runs; returns whether one was asked and whether No was its default.
struct QuestionAnswerer {
  bool asked = false;
  bool default_no = false;
  explicit QuestionAnswerer(QMessageBox::StandardButton answer) {
    QTimer::singleShot(0, [this, answer] {
      auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget());
      if (box == nullptr) return;
      asked = true;
      default_no = box->defaultButton() == box->button(QMessageBox::No);
      box->button(answer)->click();
    });
  }
};

vap::ui::SessionSummary recording_summary() {
  vap::ui::SessionSummary s;
  s.recording = true;
  s.status = "recording to /tmp/s07";
  return s;
}

}  // namespace

TEST(ExperimenterPanel, CloseDuringATrialAsksFirstAndNoKeepsTheSession) {
  ExperimenterPanel panel;
  panel.show();
  panel.set_summary(recording_summary());
  QSignalSpy close(&panel, &ExperimenterPanel::close_session_requested);

  panel.set_trial_running(true);
  {
    QuestionAnswerer no(QMessageBox::No);
    QTest::mouseClick(panel.close_button(), Qt::LeftButton);
    EXPECT_TRUE(no.asked);
    EXPECT_TRUE(no.default_no);
  }
  EXPECT_EQ(close.count(), 0);
  {
    QuestionAnswerer yes(QMessageBox::Yes);
    QTest::mouseClick(panel.close_button(), Qt::LeftButton);
    EXPECT_TRUE(yes.asked);
  }
  EXPECT_EQ(close.count(), 1);

  // Between trials: no question.
  panel.set_trial_running(false);
  QTest::mouseClick(panel.close_button(), Qt::LeftButton);
  EXPECT_EQ(close.count(), 2);
  EXPECT_EQ(QApplication::activeModalWidget(), nullptr);
}

TEST(ExperimenterPanel, ContinueWithoutRecordingOnlyWhenRecordingFailed) {
  ExperimenterPanel panel;
  panel.show();
  QSignalSpy go_on(&panel, &ExperimenterPanel::continue_without_recording_requested);
  panel.set_summary(recording_summary());
  EXPECT_FALSE(panel.continue_without_recording_button()->isVisible());

  vap::ui::SessionSummary failed;
  failed.failed = true;
  failed.status = "recording stopped: no space left on device";
  panel.set_summary(failed);
  ASSERT_TRUE(panel.continue_without_recording_button()->isVisible());
  QTest::mouseClick(panel.continue_without_recording_button(), Qt::LeftButton);
  EXPECT_EQ(go_on.count(), 1);

  panel.set_summary(recording_summary());  // recording works again
  EXPECT_FALSE(panel.continue_without_recording_button()->isVisible());
}
