// End to end, headless: the station's real widgets (offscreen), its
// controller and core in this process, vap-sim-robot and a private roscore
// as separate processes, a virtual SDL joystick driven by the test. A whole
// bin-picking trial runs under the plan chosen in the plan view; the
// simulator itself reports what is held (`rostopic echo`). The e-stop tests
// engage it from every editable widget, the joystick and station/estop, and
// while a slow scene reset service call is pending, and check the wire
// (docs/safety.md); a shutdown with the stick held sends zero motion last.
//
// One roscpp per process: run each test alone (ctest does).
#include <SDL.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <QAbstractSpinBox>
#include <QApplication>
#include <QComboBox>
#include <QLineEdit>
#include <QLineF>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QTabWidget>
#include <QTest>
#include <QTextEdit>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "../teleop/virtual_stick.hpp"
#include "core/station_core.hpp"
#include "link/ros_link.hpp"
#include "planner/task_loader.hpp"
#include "ros_harness.hpp"
#include "station/station_controller.hpp"
#include "teleop/mapping.hpp"
#include "ui/autonomy_panel.hpp"
#include "ui/camera_hud.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/main_window.hpp"
#include "ui/plan_view.hpp"
#include "ui/task_strip.hpp"

namespace {

using namespace std::chrono_literals;
using vap::app::StationController;
using vap::app::StationCore;
using vap::app::StationCoreConfig;
using vap::app::StationOptions;
using vap::teleop::test_support::VirtualStick;
using vap::test_support::Child;
using vap::test_support::PrivateRosMaster;
using vap::test_support::read_text;
using vap::test_support::run_command;
using vap::test_support::test_log;

// Runs the Qt event loop until `done` holds or `limit` passes.
bool pump_until(const std::function<bool()>& done, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    QTest::qWait(20);
  }
  return true;
}

const std::string kTaskFile = VAP_RESOURCES_DIR "/tasks/bin-picking-uncluttered-trial2.yaml";

int held_object() {
  std::string out;
  if (run_command("/usr/bin/rostopic echo -n 1 /gripper/held", &out, 15) != 0) return -2;
  const std::size_t at = out.find("data: ");
  return at == std::string::npos ? -2 : std::stoi(out.substr(at + 6));
}

struct StationE2E : ::testing::Test {
  void SetUp() override {
    if (ros::isInitialized()) GTEST_SKIP() << "roscpp was already initialised in this process: run each test alone";
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_JOYSTICK), 0) << SDL_GetError();
    sdl_ = true;
    if (SDL_NumJoysticks() != 0) GTEST_SKIP() << "a real joystick is attached; these tests need none";
    master_ = std::make_unique<PrivateRosMaster>();
    sim_ =
        std::make_unique<Child>(std::vector<std::string>{VAP_SIM_ROBOT_EXE, "_seed:=5"}, test_log("station_e2e_sim"));
    stick_ = std::make_unique<VirtualStick>("VAP Station Stick", 0x1234, 0x0051);
    StationCoreConfig config;
    config.mapping = vap::teleop::load_mapping(VAP_RESOURCES_DIR "/teleop/joystick.yaml");
    core_ = std::make_unique<StationCore>(config, vap::app::ros_link_factory(vap::app::LinkConfig{}));
    window_ = std::make_unique<vap::ui::MainWindow>();
    window_->show();
  }
  void TearDown() override {
    controller_.reset();
    window_.reset();
    core_.reset();
    stick_.reset();
    sim_.reset();
    master_.reset();
    if (sdl_) SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  }

  void start(vap::ui::PlanChoice choice, const std::string& task_file = kTaskFile, bool start_trial = true,
             StationOptions options = {}) {
    options.initial_choice = choice;
    options.task_file = task_file;
    controller_ =
        std::make_unique<StationController>(*core_, *window_, vap::planner::load_task_file(task_file), options);
    ASSERT_TRUE(pump_until(
        [&] {
          const vap::app::StationStatus s = core_->status();
          // The operator sees the camera (the HUD got a frame through the
          // controller's queued update), the link and the stick are up.
          return s.link.link_up && s.link.camera && s.vision.processed > 5 && s.control.joystick.connected &&
                 window_->hud()->has_frame();
        },
        30s))
        << core_->status().link.down_reason;
    if (!start_trial) return;
    QTest::mouseClick(window_->strip()->start_button(), Qt::LeftButton);
    ASSERT_EQ(controller_->executive().state().phase, vap::planner::Phase::Running);
  }

  void save_screenshot(const std::string& name) {
    window_->grab().save(QString::fromStdString(std::string(VAP_SCREENSHOT_DIR) + "/" + name));
  }

  bool sdl_ = false;
  std::unique_ptr<PrivateRosMaster> master_;
  std::unique_ptr<Child> sim_;
  std::unique_ptr<VirtualStick> stick_;
  std::unique_ptr<StationCore> core_;
  std::unique_ptr<vap::ui::MainWindow> window_;
  std::unique_ptr<StationController> controller_;
};

}  // namespace

// All five subtasks autonomous (VAP+ level 5): the trial runs without the
// operator and ends with the object held.
TEST_F(StationE2E, AllAutonomousTrialPicksAnObject) {
  start({vap::ui::PlanSource::kVapPlusChosenLevel, 5});
  ASSERT_TRUE(pump_until([&] { return controller_->stats().trials_ended == 1; }, 90s))
      << window_->strip()->progress().prompt.toStdString();
  save_screenshot("e2e-all-autonomous-done.png");
  const vap::planner::ExecutiveState& s = controller_->executive().state();
  EXPECT_EQ(s.outcome, vap::planner::TrialOutcome::Success) << s.reason;
  EXPECT_EQ(s.module_runs, 5);
  const vap::ui::TrialProgress& p = window_->strip()->progress();
  ASSERT_EQ(p.chips.size(), 5u);
  for (const vap::ui::ModuleChip& c : p.chips) {
    EXPECT_TRUE(c.autonomous) << c.subtask.toStdString();
    EXPECT_EQ(c.state, vap::ui::ModuleChip::State::kDone) << c.subtask.toStdString();
  }
  EXPECT_GE(held_object(), 0);
}

// The VAP+ optimum of this task (level 4) leaves object selection to the
// operator: the test clicks the object nearest the image centre on the HUD
// and pulls the virtual joystick's trigger; the robot does the rest.
TEST_F(StationE2E, MixedPlanTrialTheOperatorSelectsByClickAndTrigger) {
  start({vap::ui::PlanSource::kVapPlusOptimal, 0});
  const vap::ui::TrialProgress& p = window_->strip()->progress();
  ASSERT_EQ(p.chips.size(), 1u);
  EXPECT_FALSE(p.chips[0].autonomous);
  save_screenshot("e2e-mixed-manual-selection.png");

  // The object nearest the image centre in the newest frame.
  std::optional<vap::app::DisplayFrame> frame = core_->latest_frame();
  ASSERT_TRUE(frame && !frame->result.objects.empty());
  const cv::Point2d centre(frame->color.cols / 2.0, frame->color.rows / 2.0);
  cv::Point2d target = frame->result.objects[0].centroid_px;
  for (const vap::vision::DetectedObject& o : frame->result.objects) {
    if (std::hypot(o.centroid_px.x - centre.x, o.centroid_px.y - centre.y) <
        std::hypot(target.x - centre.x, target.y - centre.y)) {
      target = o.centroid_px;
    }
  }
  ASSERT_TRUE(window_->hud()->has_frame());
  const QPointF at = window_->hud()->image_to_widget(QPointF(target.x, target.y));
  QTest::mouseClick(window_->hud(), Qt::LeftButton, Qt::NoModifier, at.toPoint());
  ASSERT_TRUE(pump_until([&] { return core_->last_selection().request == 1; }, 5s))
      << "click at widget (" << at.x() << ", " << at.y() << ") for image (" << target.x << ", " << target.y << ")";
  ASSERT_TRUE(core_->last_selection().selection.has_value());
  EXPECT_FALSE(core_->last_selection().selection->is_point());
  // The HUD's target shows where the open fingers come down: either side of
  // its centroid, 5 cm (half the opening) at its top's distance, which at
  // the imaging pose is 0.2-0.6 m (51-154 px at 615 px focal length).
  ASSERT_TRUE(pump_until(
      [&] {
        const auto& t = window_->hud()->state().target;
        return t && t->finger_px;
      },
      5s));
  const vap::ui::HudObject t = *window_->hud()->state().target;
  const QPointF mid = ((*t.finger_px)[0] + (*t.finger_px)[1]) / 2.0;
  EXPECT_NEAR(mid.x(), t.centroid_px.x(), 1e-6);
  EXPECT_NEAR(mid.y(), t.centroid_px.y(), 1e-6);
  const double half_px = QLineF((*t.finger_px)[0], (*t.finger_px)[1]).length() / 2.0;
  EXPECT_GT(half_px, 0.05 * 615.0 / 0.6);
  EXPECT_LT(half_px, 0.05 * 615.0 / 0.2);

  const int trigger = core_->joystick().mapping().buttons.trigger;
  stick_->button(trigger, true);
  ASSERT_TRUE(pump_until([&] { return controller_->executive().state().module_runs >= 2; }, 5s));
  stick_->button(trigger, false);

  ASSERT_TRUE(pump_until([&] { return controller_->stats().trials_ended == 1; }, 90s))
      << window_->strip()->progress().prompt.toStdString();
  save_screenshot("e2e-mixed-done.png");
  const vap::planner::ExecutiveState& s = controller_->executive().state();
  EXPECT_EQ(s.outcome, vap::planner::TrialOutcome::Success) << s.reason;
  ASSERT_EQ(p.chips.size(), 5u);
  EXPECT_FALSE(p.chips[0].autonomous);
  for (std::size_t i = 1; i < p.chips.size(); ++i) EXPECT_TRUE(p.chips[i].autonomous);
  EXPECT_GE(held_object(), 0);
}

// Items 1-4 on the wire, while the robot moves on its own: Space engages the
// e-stop (the HUD shows the banner); from the next control tick only zero
// motion goes out (the link's last command, and arm/cmd_vel as `rostopic
// echo` sees it); the gripper button changes nothing; after Ctrl+R nothing
// moves until the operator presses Resume on the strip.
TEST_F(StationE2E, SpaceEngagesTheEstopAndNothingMovesUntilResume) {
  start({vap::ui::PlanSource::kVapPlusChosenLevel, 5});
  ASSERT_TRUE(pump_until([&] { return !core_->link().status().last_command.arm.is_zero(); }, 30s));
  QTest::keyClick(window_.get(), Qt::Key_Space);
  EXPECT_TRUE(core_->status().control.estop);  // engaged by the key handler itself
  const std::uint64_t ticks = core_->status().control.ticks;
  ASSERT_TRUE(pump_until([&] { return core_->status().control.ticks >= ticks + 1; }, 1s));
  EXPECT_TRUE(core_->link().status().last_command.arm.is_zero()) << "the first tick after the key still moved";
  ASSERT_TRUE(pump_until([&] { return window_->hud()->state().estop; }, 2s));
  // The banner crosses the whole HUD at mid-height (its text is white).
  const QImage hud = window_->hud()->grab().toImage();
  int red = 0;
  for (int x = 0; x < hud.width(); ++x) red += hud.pixel(x, hud.height() / 2) == vap::ui::CameraHud::kEstopColour;
  EXPECT_GT(red, hud.width() / 2);
  window_->hud()->grab().save(VAP_SCREENSHOT_DIR "/e2e-estop.png");
  const vap::teleop::Gripper gripper = core_->status().control.gripper;
  stick_->button(core_->joystick().mapping().buttons.gripper_toggle, true);
  QTest::qWait(100);
  stick_->button(core_->joystick().mapping().buttons.gripper_toggle, false);
  auto nothing_moves_for = [&](std::chrono::milliseconds span) {
    const auto until = std::chrono::steady_clock::now() + span;
    while (std::chrono::steady_clock::now() < until) {
      QTest::qWait(20);
      const vap::teleop::MotionCommand c = core_->link().status().last_command;
      if (!c.arm.is_zero() || !c.base.is_zero()) return false;
      if (c.gripper != gripper) return false;
    }
    return true;
  };
  EXPECT_TRUE(nothing_moves_for(1s)) << "motion or a gripper change went out under the e-stop";
  std::string echo;
  ASSERT_EQ(run_command("/usr/bin/rostopic echo -n 1 /arm/cmd_vel", &echo, 15), 0) << echo;
  EXPECT_NE(echo.find("linear: \n  x: 0.0\n  y: 0.0\n  z: 0.0"), std::string::npos) << echo;
  EXPECT_TRUE(window_->strip()->progress().paused);

  QTest::keyClick(window_.get(), Qt::Key_R, Qt::ControlModifier);
  ASSERT_TRUE(pump_until([&] { return !core_->status().control.estop; }, 2s));
  EXPECT_TRUE(nothing_moves_for(1500ms)) << "the robot moved after the reset, before Resume";
  EXPECT_TRUE(controller_->runner().view().awaiting_choice);
  EXPECT_EQ(controller_->executive().state().phase, vap::planner::Phase::Running);
  QTest::mouseClick(window_->strip()->resume_button(), Qt::LeftButton);
  EXPECT_TRUE(pump_until([&] { return !core_->link().status().last_command.arm.is_zero(); }, 15s))
      << "Resume did not let the robot go on";
}

// Item 1, 6 and 12: the e-stop with focus in each editable widget of the
// window (every tab), by the joystick's button and by `rostopic pub
// station/estop`; each engages at once, gives zero motion on the next tick
// and is reset for the next. The session recorder is stalled meanwhile (a
// disk that does not answer): the key still reaches the control loop while
// the recording work waits.
TEST_F(StationE2E, EstopFromEveryWidgetTheJoystickAndTheTopic) {
  // Static: the recorder outlives this body (TearDown); released at any exit.
  static std::atomic<bool> release;
  release = false;
  struct Release {
    ~Release() { release = true; }
  } release_at_exit;
  StationOptions options;
  options.recorder.before_request = [] {
    while (!release) std::this_thread::sleep_for(5ms);
  };
  start({vap::ui::PlanSource::kVapPlusChosenLevel, 5}, kTaskFile, false, options);
  auto engaged_then_reset = [&](const std::string& what) {
    ASSERT_TRUE(pump_until([&] { return core_->status().control.estop; }, 10s)) << what;
    const std::uint64_t ticks = core_->status().control.ticks;
    ASSERT_TRUE(pump_until([&] { return core_->status().control.ticks >= ticks + 1; }, 1s));
    const vap::teleop::MotionCommand c = core_->link().status().last_command;
    EXPECT_TRUE(c.arm.is_zero() && c.base.is_zero()) << what;
    ASSERT_TRUE(core_->control().reset_estop()) << what;
  };
  QList<QWidget*> editable;
  for (QWidget* w : window_->findChildren<QWidget*>()) {
    // A spin box's or combo box's own line edit is the box's focus.
    const bool inner =
        qobject_cast<QAbstractSpinBox*>(w->parentWidget()) || qobject_cast<QComboBox*>(w->parentWidget());
    if (!inner && (qobject_cast<QLineEdit*>(w) || qobject_cast<QAbstractSpinBox*>(w) || qobject_cast<QComboBox*>(w) ||
                   qobject_cast<QPlainTextEdit*>(w) || qobject_cast<QTextEdit*>(w))) {
      editable << w;
    }
  }
  ASSERT_GE(editable.size(), 3);  // at least subject, notes and the plan level box
  for (QWidget* w : editable) {
    // Bring its tab to the front, so that it can take the focus.
    for (QWidget* p = w; p != nullptr; p = p->parentWidget()) {
      if (auto* tabs = qobject_cast<QTabWidget*>(p->parentWidget() ? p->parentWidget()->parentWidget() : nullptr)) {
        if (tabs->indexOf(p) >= 0) tabs->setCurrentWidget(p);
      }
    }
    QTest::qWait(20);
    const std::string name = w->metaObject()->className() + std::string(" ") + w->objectName().toStdString() + " in " +
                             w->parentWidget()->metaObject()->className();
    if (!w->isVisible() || !w->isEnabled()) {
      std::printf("skipped (hidden or disabled now, so it cannot have the focus): %s\n", name.c_str());
      continue;
    }
    w->setFocus(Qt::OtherFocusReason);
    QTest::qWait(20);
    if (QApplication::focusWidget() != w) {
      ADD_FAILURE() << name << " did not take the focus";
      continue;
    }
    const auto before = std::chrono::steady_clock::now();
    QTest::keyClick(w, Qt::Key_Space);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before).count();
    std::printf("e-stop key with focus in %s: engaged after %.1f ms\n", name.c_str(), ms);
    EXPECT_TRUE(core_->status().control.estop) << name << ": Space did not engage the e-stop";
    engaged_then_reset(name);
  }
  // With the recorder stalled (its worker waits in before_request).
  const std::string dir = "/tmp/vap-ros-test-logs/station-e2e-slow-session";
  std::string ignored;
  run_command("rm -rf " + dir, &ignored);
  ASSERT_TRUE(controller_->open_session(dir, "s01", "slow disk"));
  controller_->recorder()->note("queued behind the stalled disk");
  QTest::qWait(100);
  const auto before = std::chrono::steady_clock::now();
  QTest::keyClick(window_.get(), Qt::Key_Space);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before).count();
  std::printf("e-stop key with the recorder stalled: engaged after %.1f ms, %zu recorder requests waiting\n", ms,
              controller_->recorder()->status().queued);
  EXPECT_TRUE(core_->status().control.estop);
  EXPECT_GT(controller_->recorder()->status().queued, 0u) << "the engage must not have waited for the recorder";
  engaged_then_reset("Space with the recorder stalled");
  const int estop_button = core_->joystick().mapping().buttons.estop;
  stick_->button(estop_button, true);
  QTest::qWait(100);
  stick_->button(estop_button, false);
  engaged_then_reset("the joystick's e-stop button");
  ASSERT_EQ(run_command("/usr/bin/rostopic pub -1 /station/estop std_msgs/Bool true", &ignored, 15), 0) << ignored;
  engaged_then_reset("station/estop");
}

namespace {
// A std_srvs/Trigger service that takes 4 s to answer (a scene reset on a
// slow robot), as a rospy node of its own: this process's roscpp is the
// station's. It appends "begin" and "end" to `marks` around its wait.
const char* const kSlowResetNode = R"(import sys, time
import rospy
from std_srvs.srv import Trigger, TriggerResponse
marks = rospy.myargv()[1]
def mark(word):
    with open(marks, 'a') as f:
        f.write(word + '\n')
def handle(_):
    mark('begin')
    time.sleep(4.0)
    mark('end')
    return TriggerResponse(success=True, message='scene reset, slowly')
rospy.init_node('slow_reset')
rospy.Service('/vap_test/slow_reset', Trigger, handle)
rospy.spin()
)";
}  // namespace

// Nothing blocks the GUI thread, which delivers the keyboard e-stop: the
// headless run's scene reset service takes 4 s to answer, and while
// the call is on its way the UI ticks go on (no trial starts yet) and Space
// engages the e-stop in the key handler itself; the trial starts only after
// the reset answered.
TEST_F(StationE2E, SlowResetServiceDoesNotDelayTheEstopKey) {
  const std::string script = "/tmp/vap-ros-test-logs/station_e2e_slow_reset.py";
  const std::string marks = "/tmp/vap-ros-test-logs/station_e2e_slow_reset.marks";
  std::remove(marks.c_str());
  {
    std::FILE* f = std::fopen(script.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(kSlowResetNode, f);
    std::fclose(f);
  }
  Child service({"/usr/bin/python3", script, marks}, test_log("station_e2e_slow_reset"));
  ASSERT_TRUE(vap::test_support::wait_for(
      [] {
        std::string out;
        return run_command("/usr/bin/rosservice list", &out, 5) == 0 &&
               out.find("/vap_test/slow_reset\n") != std::string::npos;
      },
      30s))
      << read_text(test_log("station_e2e_slow_reset"));
  StationOptions options;
  options.auto_trials = 1;
  options.reset_service = "/vap_test/slow_reset";
  start({vap::ui::PlanSource::kVapPlusChosenLevel, 5}, kTaskFile, false, options);
  ASSERT_TRUE(pump_until([&] { return read_text(marks).find("begin") != std::string::npos; }, 20s))
      << "the station did not call the reset service";
  // A GUI thread blocked in the call would only get here after its answer.
  ASSERT_EQ(read_text(marks).find("end"), std::string::npos) << "the GUI thread waited for the reset service";
  const std::uint64_t ui_ticks = controller_->stats().ui_ticks;
  const auto before = std::chrono::steady_clock::now();
  QTest::keyClick(window_.get(), Qt::Key_Space);
  const bool engaged = core_->control().status().estop;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before).count();
  std::printf("e-stop key during the slow reset call: engaged after %.1f ms\n", ms);
  EXPECT_TRUE(engaged) << "Space did not engage the e-stop while the reset call was pending";
  QTest::qWait(500);
  EXPECT_GE(controller_->stats().ui_ticks, ui_ticks + 3) << "the UI ticks stalled while the reset call was pending";
  EXPECT_EQ(read_text(marks).find("end"), std::string::npos) << "the reset call answered before the checks ran";
  EXPECT_NE(controller_->executive().state().phase, vap::planner::Phase::Running)
      << "the trial started before the scene reset answered";
  ASSERT_TRUE(core_->control().reset_estop());
  ASSERT_TRUE(pump_until([&] { return controller_->executive().state().phase == vap::planner::Phase::Running; }, 30s))
      << window_->strip()->progress().prompt.toStdString();
  EXPECT_NE(read_text(marks).find("end"), std::string::npos) << "the trial started without waiting for the reset";
}

// Every exit sends zero motion first (docs/safety.md): with the stick held
// in a manual arm mode, the arm moving, the station is taken down in the
// order of vap-station's exits (controller, window, then the core's control
// loop); the link's last command is zero arm and base motion although the
// stick is still deflected.
TEST_F(StationE2E, ShutdownWithTheStickHeldSendsZeroMotionLast) {
  start({vap::ui::PlanSource::kVapOperatorLevel, 0});
  const vap::teleop::JoystickMapping& m = core_->joystick().mapping();
  stick_->button(m.buttons.mode_cycle, true);
  QTest::qWait(120);
  stick_->button(m.buttons.mode_cycle, false);
  stick_->axis(m.y.index, 12000);
  ASSERT_TRUE(pump_until([&] { return !core_->link().status().last_command.arm.is_zero(); }, 5s))
      << "the held stick did not move the arm";
  controller_.reset();
  window_.reset();
  QTest::qWait(200);
  ASSERT_FALSE(core_->link().status().last_command.arm.is_zero()) << "the held stick's motion must still stand here";
  core_->control().stop();
  const vap::teleop::MotionCommand last = core_->link().status().last_command;
  EXPECT_TRUE(last.arm.is_zero()) << "last arm twist vx " << last.arm.vx << " vy " << last.arm.vy << " vz "
                                  << last.arm.vz;
  EXPECT_TRUE(last.base.is_zero());
  EXPECT_NE(last.zero_reasons & vap::teleop::kZeroShutdown, 0u);
}

// The VAP slider (keyboard +) changes the plan the executive uses; the
// running module keeps its mode and the next one follows the new level.
TEST_F(StationE2E, SliderChangesThePlanAtTheNextSubtaskBoundary) {
  start({vap::ui::PlanSource::kVapOperatorLevel, 0});
  const vap::planner::Executive& ex = controller_->executive();
  ASSERT_EQ(ex.state().mode, vap::planner::Mode::Manual);  // level 0: all manual
  for (int i = 0; i < 5; ++i) QTest::keyClick(window_.get(), Qt::Key_Plus);
  EXPECT_EQ(window_->autonomy()->level(), 5);
  EXPECT_EQ(ex.plan_info().level, 5);
  EXPECT_EQ(ex.plan_info().planner, "vap");
  for (vap::planner::Mode m : ex.plan()) EXPECT_EQ(m, vap::planner::Mode::Autonomous);
  EXPECT_EQ(ex.state().mode, vap::planner::Mode::Manual);  // the running module keeps its mode
  QTest::keyClick(window_.get(), Qt::Key_S);               // the operator reports it done
  EXPECT_EQ(ex.state().module_runs, 2);
  EXPECT_EQ(ex.state().mode, vap::planner::Mode::Autonomous);
  QTest::keyClick(window_.get(), Qt::Key_Minus);  // level 4: select manual again, for the next trial
  EXPECT_EQ(ex.plan_info().level, 4);
  EXPECT_EQ(ex.state().mode, vap::planner::Mode::Autonomous);
  QTest::keyClick(window_.get(), Qt::Key_Escape);
  EXPECT_EQ(ex.state().outcome, vap::planner::TrialOutcome::Aborted);
  EXPECT_EQ(window_->strip()->progress().outcome, "aborted");
}

// The task file is watched: new statistics in it recompute the plan; a file
// that no longer loads is reported and the previous task stays.
TEST_F(StationE2E, TaskFileChangesRecomputeThePlanAndBadFilesAreReported) {
  const std::string path = "/tmp/vap-ros-test-logs/station-e2e-task.yaml";
  auto write = [&](const std::string& text) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(text.c_str(), f);
    std::fclose(f);
  };
  const std::string original = read_text(kTaskFile);
  ASSERT_FALSE(original.empty()) << kTaskFile;
  write(original);
  start({vap::ui::PlanSource::kVapPlusOptimal, 0}, path, false);
  const double before = window_->plan()->analysis().all_manual;
  // New statistics: manual XY positioning now takes 500 s; the all-manual cost follows.
  const std::string from = "manual:     {p: 0.5, cost: 3.2}";
  std::string slower = original;
  const std::size_t at = slower.find(from);
  ASSERT_NE(at, std::string::npos);
  slower.replace(at, from.size(), "manual:     {p: 0.5, cost: 500}");
  write(slower);
  ASSERT_TRUE(pump_until([&] { return window_->plan()->analysis().all_manual > before + 100.0; }, 10s));
  write("format: vap-task/1\nname: broken\nsubtasks: [\n");
  ASSERT_TRUE(pump_until([&] { return window_->plan()->has_error(); }, 10s));
  EXPECT_NE(window_->plan()->error_text().toStdString().find(path), std::string::npos)
      << window_->plan()->error_text().toStdString();
  EXPECT_EQ(controller_->task().name, "bin-picking-uncluttered-trial2");
  EXPECT_EQ(controller_->task().subtasks[0].modules[1]->cost, 500.0);  // the last good version stays
}

// From recorded trials to a plan: a session recorded by the station on the
// simulator, one all-autonomous trial and one all-manual trial whose modules
// the test drives with the virtual joystick (mode button, stick, trigger), then
// `vap-stats --into` and `vap-plan` on the result; and the plan view's
// "Use session estimates" re-plans the live task without touching its file.
TEST_F(StationE2E, RecordedSessionRoundTripsThroughVapStatsIntoVapPlan) {
  const std::string dir = "/tmp/vap-ros-test-logs/station-e2e-session";
  std::string ignored;
  run_command("rm -rf " + dir, &ignored);
  start({vap::ui::PlanSource::kVapPlusChosenLevel, 5}, kTaskFile, false);
  ASSERT_TRUE(controller_->open_session(dir, "s01", "uncluttered"));
  QTest::mouseClick(window_->strip()->start_button(), Qt::LeftButton);
  ASSERT_TRUE(pump_until([&] { return controller_->stats().trials_ended == 1; }, 90s));

  // All manual: every module gets the mode button, a push of the stick and the trigger.
  window_->plan()->set_choice({vap::ui::PlanSource::kVapOperatorLevel, 0});
  window_->autonomy()->set_level(0);
  ASSERT_EQ(controller_->executive().plan_info().level, 0);
  QTest::mouseClick(window_->strip()->start_button(), Qt::LeftButton);
  const vap::teleop::JoystickMapping& m = core_->joystick().mapping();
  // Held like a person's press, and until the joystick service has seen it
  // held and then released: under load a 120 ms press can fall between two
  // of its polls, and the module never ends.
  using State = vap::teleop::JoystickState;
  auto press = [&](int button, bool State::*held) {
    stick_->button(button, true);
    QTest::qWait(120);
    ASSERT_TRUE(pump_until([&] { return core_->joystick().state().*held; }, 2s)) << "button " << button;
    stick_->button(button, false);
    ASSERT_TRUE(pump_until([&] { return !(core_->joystick().state().*held); }, 2s)) << "button " << button;
    QTest::qWait(120);
  };
  for (int module = 0; module < 8 && controller_->stats().trials_ended == 1; ++module) {
    const int runs = controller_->executive().state().module_runs;
    press(m.buttons.mode_cycle, &State::mode_cycle);
    stick_->axis(m.y.index, 12000);
    QTest::qWait(300);
    stick_->axis(m.y.index, 0);
    QTest::qWait(150);
    press(m.buttons.trigger, &State::trigger);
    ASSERT_TRUE(pump_until(
        [&] { return controller_->executive().state().module_runs > runs || controller_->stats().trials_ended == 2; },
        5s));
  }
  ASSERT_EQ(controller_->stats().trials_ended, 2);
  EXPECT_EQ(controller_->executive().state().outcome, vap::planner::TrialOutcome::Success);

  // The panel's summary and the plan view's button.
  ASSERT_TRUE(pump_until([&] { return window_->experimenter()->summary().trials == 2; }, 10s))
      << window_->experimenter()->summary().status.toStdString();
  EXPECT_EQ(window_->experimenter()->summary().estimates.size(), 10u);  // 5 subtasks x 2 modes
  const double before = window_->plan()->analysis().all_manual;
  ASSERT_TRUE(window_->plan()->load_estimates_button()->isEnabled());
  QTest::mouseClick(window_->plan()->load_estimates_button(), Qt::LeftButton);
  EXPECT_NE(window_->plan()->analysis().all_manual, before);  // re-planned on the session's costs
  EXPECT_TRUE(window_->plan()->save_task_button()->isEnabled());
  const std::string saved = controller_->save_task_with_estimates();
  ASSERT_FALSE(saved.empty());
  controller_->close_session();
  controller_->wait_for_workers();  // the recorder closes its files off the GUI thread

  std::string out;
  ASSERT_EQ(run_command(std::string(VAP_STATS_EXE) + " " + dir + " --json", &out, 30), 0) << out;
  for (const char* mode : {"\"mode\": \"autonomous\"", "\"mode\": \"manual\""}) {
    EXPECT_NE(out.find(mode), std::string::npos) << mode << "\n" << out;
  }
  EXPECT_NE(out.find("\"trials\": 2,"), std::string::npos) << out;
  const std::string into = dir + "/into.yaml";
  ASSERT_EQ(run_command(std::string(VAP_STATS_EXE) + " " + dir + " --task " + kTaskFile + " --into " + into, &out, 30),
            0)
      << out;
  EXPECT_EQ(run_command(std::string(VAP_PLAN_EXE) + " " + into, &out, 30), 0) << out;
  EXPECT_EQ(run_command(std::string(VAP_PLAN_EXE) + " " + saved, &out, 30), 0) << out;
  // The task file itself was not touched.
  EXPECT_EQ(run_command("git -C " VAP_RESOURCES_DIR " diff --quiet -- tasks/bin-picking-uncluttered-trial2.yaml", &out),
            0);
}
