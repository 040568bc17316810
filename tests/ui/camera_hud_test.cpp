// CameraHud (ui/camera_hud.hpp): rendered offscreen with grab(), checked at
// known pixels, screenshots saved under VAP_UI_SCREENSHOT_DIR; click-to-target
// with QTest::mouseClick and QSignalSpy. The paint benchmark is ui_bench.
#include "ui/camera_hud.hpp"

#include <gtest/gtest.h>

#include <QDir>
#include <QImage>
#include <QKeyEvent>
#include <QSignalSpy>
#include <QTest>
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>

#include "hud_fixtures.hpp"
#include "ui/image_convert.hpp"
#include "vision/pipeline.hpp"

namespace {

using vap::ui::CameraHud;
using vap::ui::HudObject;
using vap::ui::HudState;

using vap::ui::testing::auto_state;
using vap::ui::testing::box_object;
using vap::ui::testing::kFrameBlock;
using vap::ui::testing::kFrameGrey;
using vap::ui::testing::kPi;
using vap::ui::testing::manual_state;
using vap::ui::testing::synthetic_frame;

QImage render(CameraHud& hud) { return hud.grab().toImage().convertToFormat(QImage::Format_RGB32); }

void save(const QImage& img, const char* name) {
  const QString dir = QStringLiteral(VAP_UI_SCREENSHOT_DIR);
  ASSERT_TRUE(QDir().mkpath(dir));
  const QString path = dir + QStringLiteral("/") + QString::fromUtf8(name) + QStringLiteral(".png");
  EXPECT_TRUE(img.save(path)) << path.toStdString();
}

QRgb at(const QImage& img, QPointF p) {
  return img.pixel(static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())));
}

std::string hex(QRgb c) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%06x", c & 0xffffffu);
  return buf;
}

#define EXPECT_RGB(actual, expected) EXPECT_EQ(hex(actual), hex(expected))

// A thin antialiased line may straddle pixels: some pixel of the 3x3 around
// `p` is within `tol` of `colour` in every channel.
bool colour_near(const QImage& img, QPointF p, QRgb colour, int tol) {
  const int cx = static_cast<int>(std::floor(p.x()));
  const int cy = static_cast<int>(std::floor(p.y()));
  for (int y = cy - 1; y <= cy + 1; ++y)
    for (int x = cx - 1; x <= cx + 1; ++x) {
      if (!img.valid(x, y)) continue;
      const QRgb c = img.pixel(x, y);
      if (std::abs(qRed(c) - qRed(colour)) <= tol && std::abs(qGreen(c) - qGreen(colour)) <= tol &&
          std::abs(qBlue(c) - qBlue(colour)) <= tol)
        return true;
    }
  return false;
}

struct CameraHudTest : ::testing::Test {
  CameraHud hud;
  void SetUp() override {
    hud.resize(800, 600);
    hud.set_frame(synthetic_frame());
    hud.show();
    ASSERT_TRUE(QTest::qWaitForWindowExposed(&hud));
  }
  void click(QPointF widget_pt, Qt::MouseButton button = Qt::LeftButton) {
    QTest::mouseClick(&hud, button, Qt::NoModifier,
                      QPoint(static_cast<int>(std::floor(widget_pt.x())), static_cast<int>(std::floor(widget_pt.y()))));
  }
};

TEST_F(CameraHudTest, ImageRectKeepsTheAspectRatioCentred) {
  EXPECT_EQ(hud.image_rect(), QRectF(0, 0, 800, 600));
  hud.resize(1280, 600);  // wider: bars left and right
  EXPECT_EQ(hud.image_rect(), QRectF(240, 0, 800, 600));
  hud.resize(800, 800);  // taller: bars above and below
  EXPECT_EQ(hud.image_rect(), QRectF(0, 100, 800, 600));
  hud.resize(1280, 720);
  EXPECT_EQ(hud.image_rect(), QRectF(160, 0, 960, 720));
  hud.clear_frame();
  EXPECT_TRUE(hud.image_rect().isEmpty());
  EXPECT_FALSE(hud.has_frame());
  hud.set_frame(synthetic_frame());
  EXPECT_TRUE(hud.has_frame());
  hud.set_frame(QImage());  // a null frame is clear_frame()
  EXPECT_FALSE(hud.has_frame());
}

TEST_F(CameraHudTest, SetFrameKeepsTheNewestOfAnyConvertedType) {
  hud.set_frame(vap::ui::to_qimage(cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 255))));  // red
  hud.set_frame(vap::ui::to_qimage(cv::Mat(240, 320, CV_8UC1, cv::Scalar(77))));         // newest: grey, half size
  EXPECT_EQ(hud.frame_size(), QSize(320, 240));
  QImage img = render(hud);
  EXPECT_RGB(img.pixel(250, 100), qRgb(77, 77, 77));
  hud.set_frame(vap::ui::to_qimage(cv::Mat(480, 640, CV_8UC4, cv::Scalar(10, 20, 30, 255))));  // BGRA
  img = render(hud);
  EXPECT_RGB(img.pixel(250, 100), qRgb(30, 20, 10));
}

TEST_F(CameraHudTest, MappingRoundTripAndPixelCentreConvention) {
  for (const QSize size : {QSize(800, 600), QSize(1280, 600), QSize(700, 900), QSize(1280, 720)}) {
    hud.resize(size);
    const QRectF r = hud.image_rect();
    // OpenCV convention: the frame spans [-0.5, w-0.5]; its centre is ((w-1)/2, (h-1)/2).
    const QPointF tl = hud.image_to_widget({-0.5, -0.5});
    EXPECT_NEAR(tl.x(), r.left(), 1e-9);
    EXPECT_NEAR(tl.y(), r.top(), 1e-9);
    const QPointF br = hud.image_to_widget({639.5, 479.5});
    EXPECT_NEAR(br.x(), r.right(), 1e-9);
    EXPECT_NEAR(br.y(), r.bottom(), 1e-9);
    const QPointF c = hud.image_to_widget({319.5, 239.5});
    EXPECT_NEAR(c.x(), r.center().x(), 1e-9);
    EXPECT_NEAR(c.y(), r.center().y(), 1e-9);
    for (const QPointF p : {QPointF(0, 0), QPointF(17.25, 401.5), QPointF(639, 479), QPointF(320, 10)}) {
      const QPointF back = hud.widget_to_image(hud.image_to_widget(p));
      EXPECT_NEAR(back.x(), p.x(), 1e-9);
      EXPECT_NEAR(back.y(), p.y(), 1e-9);
    }
    const QPointF w(r.left() + 33.3, r.top() + 77.7);
    const QPointF back = hud.image_to_widget(hud.widget_to_image(w));
    EXPECT_NEAR(back.x(), w.x(), 1e-9);
    EXPECT_NEAR(back.y(), w.y(), 1e-9);
  }
}

TEST_F(CameraHudTest, ManualStateReticleAndIndicator) {
  hud.set_state(manual_state());
  const QImage img = render(hud);
  save(img, "hud_manual");
  ASSERT_EQ(img.size(), QSize(800, 600));
  // Reticle centre dot at the image centre, which the frame paints grey.
  const QImage frame = synthetic_frame();
  EXPECT_RGB(frame.pixel(320, 240), kFrameGrey);
  EXPECT_RGB(at(img, {400, 300}), CameraHud::kReticleColour);
  EXPECT_NE(at(img, {400, 300}) & 0xffffff, kFrameGrey & 0xffffff);
  // The frame itself is drawn (a plain table pixel and a block pixel).
  EXPECT_RGB(at(img, {250, 100}), kFrameGrey);
  EXPECT_RGB(at(img, hud.image_to_widget({100, 400})), kFrameBlock);
  // MANUAL indicator: amber fill in its left padding (its box starts 12 px in
  // from the image corner at 600 px height), dark text inside.
  EXPECT_EQ(hud.mode_indicator_text(), QStringLiteral("MANUAL"));
  EXPECT_RGB(at(img, {19, 33}), CameraHud::kManualColour);
  int dark = 0;
  for (int y = 14; y < 52; ++y)
    for (int x = 14; x < 140; ++x)
      if (qGray(img.pixel(x, y)) < 60) ++dark;
  EXPECT_GT(dark, 60);  // the black "MANUAL" text
  // Target: thick magenta box edge (midpoint of its first edge) and the lime
  // grasp line inside the box, off the centroid dot.
  const HudObject t = *manual_state().target;
  const QPointF on_edge = hud.image_to_widget(t.corners_px[0] * 0.75 + t.corners_px[1] * 0.25);
  EXPECT_RGB(at(img, on_edge), CameraHud::kTargetColour);
  const double g = t.grasp_angle_deg * kPi / 180.0;
  const QPointF on_grasp = hud.image_to_widget(t.centroid_px) + QPointF(std::cos(g), -std::sin(g)) * 12.0;
  EXPECT_RGB(at(img, on_grasp), CameraHud::kGraspColour);
  // A non-target object is drawn thin in the object colour.
  const HudObject o = manual_state().objects[0];
  const QPointF left_mid = hud.image_to_widget((o.corners_px[0] + o.corners_px[3]) / 2);
  EXPECT_TRUE(colour_near(img, left_mid, CameraHud::kObjectColour, 60));
  EXPECT_FALSE(colour_near(img, left_mid + QPointF(40, 0), CameraHud::kObjectColour, 60));  // inside: the block
}

// With the target's finger marks known (where the open fingers come down,
// behaviors::finger_marks_px) the grasp line runs out to them, 100 px from
// the centroid here; without them it ends a little beyond the box (about 70
// image px for this one), so 90 px out shows the frame.
TEST_F(CameraHudTest, TheGraspLineEndsAtTheFingerMarksWhenTheyAreKnown) {
  HudState s = manual_state();
  const double g = s.target->grasp_angle_deg * kPi / 180.0;
  const QPointF along(std::cos(g), -std::sin(g));
  const QPointF c = s.target->centroid_px;
  const QPointF at_90 = hud.image_to_widget(c + along * 90.0);
  hud.set_state(s);
  EXPECT_FALSE(colour_near(render(hud), at_90, CameraHud::kGraspColour, 60));
  s.target->finger_px = {{c - along * 100.0, c + along * 100.0}};
  hud.set_state(s);
  const QImage img = render(hud);
  EXPECT_RGB(at(img, at_90), CameraHud::kGraspColour);
  EXPECT_RGB(at(img, hud.image_to_widget(c - along * 90.0)), CameraHud::kGraspColour);
}

// The pixels of exactly `colour` in the image.
int count_of(const QImage& img, QRgb colour) {
  int n = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) n += (img.pixel(x, y) & 0xffffffu) == (colour & 0xffffffu);
  return n;
}

// In clutter a neighbour's label often lies where the target's goes: the
// target's label is on an opaque dark panel (rgb 8, 10, 14), the others on a
// translucent one, through which the frame shows.
TEST_F(CameraHudTest, TheTargetsLabelIsOnAnOpaquePanelOverANeighboursLabel) {
  HudState s = manual_state();
  s.objects.push_back(box_object(4, {470, 265}, 50, 30, 0, 0));  // just above the target, its label under the target's
  const QRgb panel = qRgb(8, 10, 14);
  hud.set_state(s);
  const int with_target = count_of(render(hud), panel);
  s.target.reset();
  hud.set_state(s);
  const int without = count_of(render(hud), panel);
  EXPECT_GT(with_target, without + 500) << with_target << " vs " << without;
}

TEST_F(CameraHudTest, AutoStateIndicatorIsGreenWithOtherText) {
  hud.set_state(manual_state());
  const QImage manual = render(hud);
  hud.set_state(auto_state());
  const QImage img = render(hud);
  save(img, "hud_auto");
  EXPECT_EQ(hud.mode_indicator_text(), QStringLiteral("AUTO"));
  EXPECT_RGB(at(img, {19, 33}), CameraHud::kAutoColour);
  int white = 0;
  for (int y = 14; y < 52; ++y)
    for (int x = 14; x < 140; ++x)
      if (qGray(img.pixel(x, y)) > 220) ++white;
  EXPECT_GT(white, 40);  // the white "AUTO" text
  // The indicator's pixels differ beyond the fill colour (the text differs).
  EXPECT_NE(img.copy(12, 12, 130, 42), manual.copy(12, 12, 130, 42));
  EXPECT_RGB(at(img, {400, 300}), CameraHud::kReticleColour);
}

TEST_F(CameraHudTest, EstopBannerIsRedAcrossTheWidth) {
  HudState s = manual_state();
  s.estop = true;
  hud.set_state(s);
  const QImage img = render(hud);
  save(img, "hud_estop");
  // Band: max(70, 0.18 * 600) = 108 px high, centred: rows 246..353.
  for (int x = 0; x < 800; x += 5) {
    EXPECT_RGB(img.pixel(x, 249), CameraHud::kEstopColour) << "x " << x;
    EXPECT_RGB(img.pixel(x, 350), CameraHud::kEstopColour) << "x " << x;
  }
  // Over everything: also where the reticle and the side distances are.
  EXPECT_RGB(img.pixel(30, 300), CameraHud::kEstopColour);
  EXPECT_RGB(img.pixel(770, 300), CameraHud::kEstopColour);
  // The white "E-STOP" text in the middle of the band.
  int white = 0;
  for (int y = 250; y < 350; ++y)
    for (int x = 250; x < 550; ++x)
      if (qGray(img.pixel(x, y)) > 230) ++white;
  EXPECT_GT(white, 500);
  // A red frame round the widget.
  EXPECT_RGB(img.pixel(2, 100), CameraHud::kEstopColour);
  EXPECT_RGB(img.pixel(797, 500), CameraHud::kEstopColour);
  EXPECT_RGB(img.pixel(400, 1), CameraHud::kEstopColour);
  EXPECT_RGB(img.pixel(400, 598), CameraHud::kEstopColour);
}

TEST_F(CameraHudTest, NoCameraStateIsDarkWithoutFrameColours) {
  HudState s = manual_state();
  s.link_up = false;
  s.link_text = QStringLiteral("DOWN 1.2 s");
  s.fps = 0;
  s.image_age_s = -1;
  hud.set_state(s);
  hud.clear_frame();
  const QImage bare = render(hud);
  hud.set_no_camera_reason(QStringLiteral("link down: no colour frame for 1.2 s"));
  const QImage img = render(hud);
  save(img, "hud_no_camera");
  EXPECT_FALSE(hud.has_frame());
  EXPECT_NE(img, bare);  // the reason text is drawn
  int dark = 0;
  int frame_coloured = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const QRgb c = img.pixel(x, y) & 0xffffff;
      if (c == (kFrameGrey & 0xffffff) || c == (kFrameBlock & 0xffffff)) ++frame_coloured;
      if (qRed(c) < 60 && qGreen(c) < 60 && qBlue(c) < 60) ++dark;
    }
  EXPECT_EQ(frame_coloured, 0);
  EXPECT_GT(dark, img.width() * img.height() * 85 / 100);
  EXPECT_RGB(img.pixel(400, 150), CameraHud::kNoCameraColour);
  EXPECT_RGB(img.pixel(400, 5), CameraHud::kNoCameraColour);
  EXPECT_RGB(img.pixel(5, 300), CameraHud::kNoCameraColour);
  // The big "NO CAMERA" text: light pixels in the middle band.
  int light = 0;
  for (int y = 255; y < 335; ++y)
    for (int x = 150; x < 650; ++x)
      if (qGray(img.pixel(x, y)) > 200) ++light;
  EXPECT_GT(light, 1000);
  // Clicks do nothing without a frame.
  QSignalSpy spy(&hud, &CameraHud::target_requested);
  click({400, 300});
  EXPECT_EQ(spy.count(), 0);
}

TEST_F(CameraHudTest, LetterboxBarsBesideAndAboveTheFrame) {
  hud.set_state(manual_state());
  hud.resize(1280, 600);
  QImage img = render(hud);
  save(img, "hud_letterbox_wide");
  for (const QPoint p :
       {QPoint(100, 300), QPoint(1180, 300), QPoint(0, 0), QPoint(239, 599), QPoint(1040, 10), QPoint(1279, 599)})
    EXPECT_RGB(img.pixel(p), CameraHud::kLetterboxColour) << p.x() << "," << p.y();
  EXPECT_RGB(img.pixel(250 + 240, 100), kFrameGrey);  // inside the image
  EXPECT_RGB(img.pixel(640, 300), CameraHud::kReticleColour);
  // Indicators stay on the video: MANUAL 12 px in from the image corner.
  EXPECT_RGB(img.pixel(240 + 19, 33), CameraHud::kManualColour);

  hud.resize(800, 800);
  img = render(hud);
  save(img, "hud_letterbox_tall");
  for (const QPoint p : {QPoint(400, 50), QPoint(400, 750), QPoint(0, 99), QPoint(799, 700)})
    EXPECT_RGB(img.pixel(p), CameraHud::kLetterboxColour) << p.x() << "," << p.y();
  EXPECT_RGB(img.pixel(400, 400), CameraHud::kReticleColour);
}

TEST_F(CameraHudTest, ClickOnObjectEmitsItsId) {
  hud.set_state(manual_state());
  QSignalSpy spy(&hud, &CameraHud::target_requested);
  const HudState s = manual_state();
  // On object 2's centroid.
  click(hud.image_to_widget(s.objects[1].centroid_px));
  ASSERT_EQ(spy.count(), 1);
  QPointF p = spy.at(0).at(0).toPointF();
  EXPECT_EQ(spy.at(0).at(1).toInt(), 2);
  EXPECT_NEAR(p.x(), 470, 1.0);
  EXPECT_NEAR(p.y(), 330, 1.0);
  // Inside object 1's box, far (> snap radius) from its centroid.
  click(hud.image_to_widget({90, 310}));
  ASSERT_EQ(spy.count(), 2);
  EXPECT_EQ(spy.at(1).at(1).toInt(), 1);
  // Outside the tiny object 3's box but within the snap radius of its centroid.
  click(hud.image_to_widget({430 + 10, 120}));
  ASSERT_EQ(spy.count(), 3);
  EXPECT_EQ(spy.at(2).at(1).toInt(), 3);
}

TEST_F(CameraHudTest, ObjectAtPrefersTheNearestCentroid) {
  HudState s;
  s.objects = {box_object(7, {100, 100}, 200, 200, 0, 0), box_object(8, {150, 100}, 40, 40, 0, 0)};
  hud.set_state(s);
  EXPECT_EQ(hud.object_at({145, 100}), 8);  // inside both boxes: 8's centroid is nearer
  EXPECT_EQ(hud.object_at({40, 100}), 7);
  EXPECT_EQ(hud.object_at({300, 300}), -1);
  EXPECT_EQ(hud.object_at({100 + 100 + 11, 100}), -1);  // 11 px past 7's box, 111 px from its centroid
}

TEST_F(CameraHudTest, ClickOnEmptyTableEmitsPointTarget) {
  hud.set_state(manual_state());
  QSignalSpy spy(&hud, &CameraHud::target_requested);
  for (const QPointF target : {QPointF(520, 110), QPointF(33, 44), QPointF(600.25, 470.75)}) {
    spy.clear();
    click(hud.image_to_widget(target));
    ASSERT_EQ(spy.count(), 1);
    EXPECT_EQ(spy.at(0).at(1).toInt(), -1);
    const QPointF p = spy.at(0).at(0).toPointF();
    EXPECT_NEAR(p.x(), target.x(), 1.0);
    EXPECT_NEAR(p.y(), target.y(), 1.0);
  }
  // Letterboxed: the mapping accounts for the bar.
  hud.resize(1280, 600);
  spy.clear();
  click(hud.image_to_widget({520, 110}));
  ASSERT_EQ(spy.count(), 1);
  EXPECT_NEAR(spy.at(0).at(0).toPointF().x(), 520, 1.0);
  EXPECT_NEAR(spy.at(0).at(0).toPointF().y(), 110, 1.0);
}

TEST_F(CameraHudTest, ClickOnLetterboxOrWithOtherButtonEmitsNothing) {
  hud.set_state(manual_state());
  hud.resize(1280, 600);
  QSignalSpy spy(&hud, &CameraHud::target_requested);
  click({100, 300});
  click({1200, 10});
  click({239, 300});  // last bar column
  EXPECT_EQ(spy.count(), 0);
  click({640, 300}, Qt::RightButton);
  EXPECT_EQ(spy.count(), 0);
  click({240, 300});  // first image column
  EXPECT_EQ(spy.count(), 1);
}

TEST_F(CameraHudTest, YawLineDrawnAtTheGivenAngle) {
  HudState s = manual_state();
  s.mode_text = QStringLiteral("YAW SELECT");
  s.prompt = QStringLiteral("Twist to set the gripper angle, then pull the trigger");
  s.objects.clear();
  s.target.reset();
  const QPointF c(400, 300);
  auto along = [&](double deg, double r) {
    const double a = deg * kPi / 180.0;
    return c + QPointF(std::cos(a), -std::sin(a)) * r;
  };
  const QImage none = render(hud);
  EXPECT_NE(at(none, along(30, 150)), CameraHud::kYawColour);

  s.yaw_selection_rad = 30 * kPi / 180.0;
  hud.set_state(s);
  QImage img = render(hud);
  save(img, "hud_yaw_select");
  for (const double r : {60.0, 150.0, 200.0, -150.0}) EXPECT_RGB(at(img, along(30, r)), CameraHud::kYawColour) << r;
  EXPECT_NE(at(img, along(120, 150)), CameraHud::kYawColour);
  EXPECT_NE(at(img, along(60, 150)), CameraHud::kYawColour);

  s.yaw_selection_rad = 120 * kPi / 180.0;  // the twist turned it
  hud.set_state(s);
  img = render(hud);
  EXPECT_RGB(at(img, along(120, 150)), CameraHud::kYawColour);
  EXPECT_RGB(at(img, along(120, -180)), CameraHud::kYawColour);
  EXPECT_NE(at(img, along(30, 150)), CameraHud::kYawColour);
  EXPECT_RGB(at(img, c), CameraHud::kReticleColour);  // the reticle stays on top
}

TEST_F(CameraHudTest, StrongFocusAndKeysPropagateToTheParent) {
  struct Parent : QWidget {
    int keys = 0;
    void keyPressEvent(QKeyEvent* e) override {
      ++keys;
      e->accept();
    }
  } parent;
  auto* child = new CameraHud(&parent);
  EXPECT_EQ(child->focusPolicy(), Qt::StrongFocus);
  QTest::keyClick(child, Qt::Key_Space);
  QTest::keyClick(child, Qt::Key_M);
  EXPECT_EQ(parent.keys, 2);
}

TEST_F(CameraHudTest, ToHudObjectTakesTheGraspBox) {
  vap::vision::DetectedObject d;
  d.id = 4;
  d.centroid_px = {10.5, 20.25};
  d.grasp_angle_deg = 135;
  d.grasp.valid = true;
  d.grasp.corners = {cv::Point2f(1, 2), cv::Point2f(3, 2), cv::Point2f(3, 5), cv::Point2f(1, 5)};
  HudObject h = vap::ui::to_hud_object(d);
  EXPECT_EQ(h.id, 4);
  EXPECT_EQ(h.centroid_px, QPointF(10.5, 20.25));
  EXPECT_EQ(h.grasp_angle_deg, 135);
  EXPECT_EQ(h.corners_px[2], QPointF(3, 5));
  d.grasp.valid = false;
  d.min_area_rect = cv::RotatedRect(cv::Point2f(50, 60), cv::Size2f(10, 4), 0);
  h = vap::ui::to_hud_object(d);
  double minx = 1e9, maxx = -1e9;
  for (const QPointF& p : h.corners_px) {
    minx = std::min(minx, p.x());
    maxx = std::max(maxx, p.x());
  }
  EXPECT_NEAR(minx, 45, 1e-4);
  EXPECT_NEAR(maxx, 55, 1e-4);
  EXPECT_FALSE(h.height_m.has_value());
  d.height_m = 0.0425;
  EXPECT_EQ(vap::ui::to_hud_object(d).height_m, 0.0425);
}

// Each box is labelled with its number and how high it stands, in cm.
TEST_F(CameraHudTest, ObjectLabelsSayHowHighEachObjectStands) {
  HudObject o;
  o.id = 3;
  EXPECT_EQ(vap::ui::object_label(o), QStringLiteral("3"));
  o.height_m = 0.0427;
  EXPECT_EQ(vap::ui::object_label(o), QStringLiteral("3  4.3 cm"));
  o.height_m = 0.002;
  EXPECT_EQ(vap::ui::object_label(o), QStringLiteral("3  0.2 cm"));
}

// At 1280x720 (the station's usual view) the 640x480 frame fills the middle
// 960x720 with bars beside it, the indicators sit on the frame, and the
// joystick badge turns from kOkColour to kBadColour when it is lost.
TEST_F(CameraHudTest, At1280x720TheFrameIsLetterboxedAndTheBadgesFollowTheJoystick) {
  hud.resize(1280, 720);
  hud.set_state(manual_state());
  const QImage manual = render(hud);
  save(manual, "hud_manual_1280x720");
  ASSERT_EQ(hud.image_rect(), QRectF(160, 0, 960, 720));
  for (const QPoint p : {QPoint(0, 0), QPoint(159, 360), QPoint(1120, 360), QPoint(1279, 719)})
    EXPECT_RGB(manual.pixel(p), CameraHud::kLetterboxColour) << p.x() << "," << p.y();
  EXPECT_RGB(at(manual, hud.image_to_widget({250, 100})), kFrameGrey);
  EXPECT_RGB(at(manual, hud.image_to_widget({100, 400})), kFrameBlock);
  EXPECT_RGB(manual.pixel(640, 360), CameraHud::kReticleColour);
  // MANUAL indicator 12 * 1.2 px in from the frame's corner, not on the bar.
  EXPECT_RGB(manual.pixel(160 + 22, 40), CameraHud::kManualColour);
  EXPECT_RGB(manual.pixel(150, 40), CameraHud::kLetterboxColour);

  // The badges' column at the top right of the frame: joystick OK (green)
  // below the link badge, then missing (red).
  auto count = [](const QImage& img, QRgb colour) {
    int n = 0;
    for (int y = 50; y < 85; ++y)
      for (int x = 960; x < 1110; ++x)
        if ((img.pixel(x, y) & 0xffffff) == (colour & 0xffffff)) ++n;
    return n;
  };
  EXPECT_GT(count(manual, CameraHud::kOkColour), 800);
  EXPECT_EQ(count(manual, CameraHud::kBadColour), 0);
  HudState s = auto_state();
  s.joystick_connected = false;
  s.joystick_text.clear();
  s.centre_m.reset();
  hud.set_state(s);
  const QImage lost = render(hud);
  save(lost, "hud_auto_1280x720_no_joystick");
  EXPECT_GT(count(lost, CameraHud::kBadColour), 800);
  EXPECT_EQ(count(lost, CameraHud::kOkColour), 0);
  EXPECT_RGB(lost.pixel(160 + 22, 40), CameraHud::kAutoColour);
}

// The reason motion is zeroed: a band of kMotionNoteColour with dark text
// across the lower middle of the frame, only while a note is set; it stays
// apart from the e-stop band, and shows without a frame too.
TEST_F(CameraHudTest, MotionNoteIsALargeBandInTheLowerMiddle) {
  hud.set_state(manual_state());
  const QRectF band = hud.motion_note_rect();
  // 800x600: 54 px high (9%), centred at 72% of the height: rows 405..458.
  EXPECT_EQ(band, QRectF(0, 405, 800, 54));
  const QImage without = render(hud);
  for (const int x : {5, 400, 795}) EXPECT_NE(hex(without.pixel(x, 410)), hex(CameraHud::kMotionNoteColour));

  HudState s = manual_state();
  s.motion_note = QStringLiteral("Station window not focused");
  hud.set_state(s);
  const QImage img = render(hud);
  save(img, "hud_motion_note");
  for (int x = 0; x < 800; x += 7) {  // the ends of the band, clear of the text
    EXPECT_RGB(img.pixel(x, 408), CameraHud::kMotionNoteColour) << "x " << x;
    EXPECT_RGB(img.pixel(x, 454), CameraHud::kMotionNoteColour) << "x " << x;
  }
  // Large dark text in the middle of the band (half its height).
  int dark = 0;
  int dark_rows_top = 1000, dark_rows_bottom = -1;
  for (int y = 409; y < 454; ++y)
    for (int x = 150; x < 650; ++x)
      if (qGray(img.pixel(x, y)) < 60) {
        ++dark;
        dark_rows_top = std::min(dark_rows_top, y);
        dark_rows_bottom = std::max(dark_rows_bottom, y);
      }
  EXPECT_GT(dark, 800);
  EXPECT_GE(dark_rows_bottom - dark_rows_top, 18);  // letters at least 19 px high
  // The reticle and the prompt are still drawn.
  EXPECT_RGB(img.pixel(400, 300), CameraHud::kReticleColour);

  // With the e-stop: both bands, the e-stop's (rows 246..353) untouched.
  s.estop = true;
  hud.set_state(s);
  const QImage stopped = render(hud);
  EXPECT_RGB(stopped.pixel(30, 250), CameraHud::kEstopColour);
  EXPECT_RGB(stopped.pixel(30, 408), CameraHud::kMotionNoteColour);

  // Without a frame: across the widget, at the same height.
  hud.clear_frame();
  const QImage no_camera = render(hud);
  EXPECT_RGB(no_camera.pixel(30, 408), CameraHud::kMotionNoteColour);
}

}  // namespace
