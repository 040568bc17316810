// The task strip (ui/task_strip.hpp): the paused state after an e-stop offers
// Resume, Mark failed and Abort, and nothing else.
#include "ui/task_strip.hpp"

#include <gtest/gtest.h>

#include <QLabel>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>

using vap::ui::TaskStrip;
using vap::ui::TrialProgress;

namespace {

TrialProgress running_module() {
  TrialProgress p;
  p.trial = 2;
  p.running = true;
  p.chips = {{"Lift", true, vap::ui::ModuleChip::State::kRunning}};
  p.prompt = "Robot: lifting the object";
  p.can_report = true;
  return p;
}

bool strip_shows(const TaskStrip& strip, const QString& text) {
  for (const QLabel* label : strip.findChildren<QLabel*>())
    if (label->text().contains(text)) return true;
  return false;
}

}  // namespace

TEST(TaskStrip, PausedShowsTheReasonAndOnlyTheThreeChoices) {
  TaskStrip strip;
  strip.show();
  strip.set_progress(running_module());
  EXPECT_FALSE(strip.resume_button()->isVisible());
  EXPECT_TRUE(strip.success_button()->isEnabled());
  EXPECT_TRUE(strip.soft_error_button()->isEnabled());
  EXPECT_TRUE(strip_shows(strip, "Robot: lifting the object"));

  TrialProgress paused = running_module();
  paused.paused = true;
  paused.pause_reason = "E-STOP during Lift";
  strip.set_progress(paused);
  EXPECT_TRUE(strip_shows(strip, "E-STOP during Lift"));
  EXPECT_FALSE(strip_shows(strip, "Robot: lifting the object"));  // the module's prompt no longer applies
  ASSERT_TRUE(strip.resume_button()->isVisible());
  EXPECT_TRUE(strip.resume_button()->isEnabled());
  EXPECT_TRUE(strip.resume_button()->text().contains("(R)"));
  EXPECT_TRUE(strip.hard_fault_button()->isEnabled());
  EXPECT_EQ(strip.hard_fault_button()->text(), "Mark failed (F)");
  EXPECT_TRUE(strip.abort_button()->isEnabled());
  EXPECT_TRUE(strip.abort_button()->text().contains("(Esc)"));
  EXPECT_FALSE(strip.success_button()->isEnabled());
  EXPECT_FALSE(strip.soft_error_button()->isEnabled());
  EXPECT_FALSE(strip.start_button()->isEnabled());

  QSignalSpy resume(&strip, &TaskStrip::resume_requested);
  QSignalSpy failed(&strip, &TaskStrip::hard_fault_requested);
  QTest::mouseClick(strip.resume_button(), Qt::LeftButton);
  EXPECT_EQ(resume.count(), 1);
  QTest::mouseClick(strip.hard_fault_button(), Qt::LeftButton);
  EXPECT_EQ(failed.count(), 1);

  // Resumed: back to the module's own controls.
  strip.set_progress(running_module());
  EXPECT_FALSE(strip.resume_button()->isVisible());
  EXPECT_EQ(strip.hard_fault_button()->text(), "Hard fault (F)");
  EXPECT_TRUE(strip.success_button()->isEnabled());
}
