#include "ui/camera_hud.hpp"

#include <QFontMetricsF>
#include <QLineF>
#include <QMouseEvent>
#include <QPaintEvent>
#include <QPainter>
#include <QPainterPath>
#include <QPolygonF>
#include <algorithm>
#include <cmath>
#include <limits>

#include "vision/object_outline.hpp"
#include "vision/pipeline.hpp"

namespace vap::ui {

namespace {

constexpr double kPi = 3.14159265358979323846;

const QColor kText(0xf4, 0xf6, 0xf8);
const QColor kDimText(0xb4, 0xb9, 0xc2);
const QColor kDarkText(0x14, 0x14, 0x14);
const QColor kPanel(8, 10, 14, 165);  // translucent backing of indicators
const QColor kHalo(0, 0, 0, 150);     // dark outline under lines drawn on the video
const QColor kPanelEdge(255, 255, 255, 40);

QColor opaque(QRgb c) { return QColor::fromRgb(c); }

bool finite(double v) { return std::isfinite(v); }

QFont hud_font(const QFont& base, double px, bool bold) {
  QFont f = base;
  f.setFamily(QStringLiteral("DejaVu Sans"));
  f.setPixelSize(std::max(8, static_cast<int>(std::lround(px))));
  f.setBold(bold);
  f.setStyleStrategy(QFont::PreferAntialias);
  return f;
}

// A line drawn over the video: a dark halo, then the colour, so it reads on
// any background.
void halo_line(QPainter& p, const QLineF& line, const QColor& colour, double width) {
  p.setPen(QPen(kHalo, width + 3.0, Qt::SolidLine, Qt::RoundCap));
  p.drawLine(line);
  p.setPen(QPen(colour, width, Qt::SolidLine, Qt::RoundCap));
  p.drawLine(line);
}

void halo_polygon(QPainter& p, const QPolygonF& poly, const QColor& colour, double width) {
  p.setBrush(Qt::NoBrush);
  p.setPen(QPen(kHalo, width + 3.0, Qt::SolidLine, Qt::RoundCap, Qt::RoundJoin));
  p.drawPolygon(poly);
  p.setPen(QPen(colour, width, Qt::SolidLine, Qt::RoundCap, Qt::RoundJoin));
  p.drawPolygon(poly);
}

void panel(QPainter& p, const QRectF& r, const QColor& fill, double radius) {
  p.setPen(QPen(kPanelEdge, 1.0));
  p.setBrush(fill);
  p.drawRoundedRect(r, radius, radius);
}

// Text in a translucent panel; `anchor` is the panel's corner or edge point
// named by `align` (e.g. Qt::AlignRight | Qt::AlignTop: anchor = top right).
QRectF text_panel(QPainter& p, const QPointF& anchor, Qt::Alignment align, const QString& text, const QFont& font,
                  const QColor& colour, const QColor& fill, double pad) {
  const QFontMetricsF fm(font);
  const QSizeF size(fm.horizontalAdvance(text) + 2 * pad, fm.height() + pad);
  QPointF tl = anchor;
  if (align & Qt::AlignRight) tl.rx() -= size.width();
  if (align & Qt::AlignHCenter) tl.rx() -= size.width() / 2;
  if (align & Qt::AlignBottom) tl.ry() -= size.height();
  if (align & Qt::AlignVCenter) tl.ry() -= size.height() / 2;
  const QRectF r(tl, size);
  panel(p, r, fill, pad * 0.6);
  p.setFont(font);
  p.setPen(colour);
  p.drawText(r, Qt::AlignCenter, text);
  return r;
}

QString cm_text(const std::optional<double>& m) {
  if (!m || !finite(*m)) return QStringLiteral("-- cm");
  return QString::number(*m * 100.0, 'f', 1) + QStringLiteral(" cm");
}

// Unit direction of an angle measured counter-clockwise on screen from +x
// (image y points down).
QPointF screen_dir(double rad) { return {std::cos(rad), -std::sin(rad)}; }

QPointF unit(QPointF v) {
  const double n = std::hypot(v.x(), v.y());
  return n > 0 ? v / n : QPointF(1, 0);
}

// Small filled triangle pointing left (dir = -1) or right (dir = +1).
void arrow(QPainter& p, QPointF tip, double size, int dir, const QColor& colour) {
  const double d = dir;
  QPolygonF tri;
  tri << tip << QPointF(tip.x() - d * size, tip.y() - size * 0.7) << QPointF(tip.x() - d * size, tip.y() + size * 0.7);
  p.setPen(Qt::NoPen);
  p.setBrush(colour);
  p.drawPolygon(tri);
}

}  // namespace

HudObject to_hud_object(const vision::DetectedObject& object) {
  HudObject h;
  h.id = object.id;
  h.centroid_px = QPointF(object.centroid_px.x, object.centroid_px.y);
  h.grasp_angle_deg = object.grasp_angle_deg;
  h.height_m = object.height_m;
  const std::array<cv::Point2f, 4> corners = vision::object_outline(object);
  for (std::size_t i = 0; i < 4; ++i)
    h.corners_px[i] = QPointF(static_cast<double>(corners[i].x), static_cast<double>(corners[i].y));
  return h;
}

QString object_label(const HudObject& o) {
  QString text = QString::number(o.id);
  if (o.height_m && std::isfinite(*o.height_m)) text += QStringLiteral("  %1 cm").arg(*o.height_m * 100.0, 0, 'f', 1);
  return text;
}

CameraHud::CameraHud(QWidget* parent) : QWidget(parent) {
  setFocusPolicy(Qt::StrongFocus);
  setAttribute(Qt::WA_OpaquePaintEvent);  // paintEvent fills every pixel
  setMinimumSize(minimumSizeHint());
}

void CameraHud::set_frame(const QImage& frame) {
  if (frame.isNull()) {
    clear_frame();
    return;
  }
  // Kept in a format the raster engine draws without converting on every
  // paint (a scaled RGB888 frame costs about 1.5 ms more per paint at 1280x720).
  const QImage::Format f = frame.format();
  if (f == QImage::Format_RGB32 || f == QImage::Format_ARGB32_Premultiplied)
    frame_ = frame;
  else
    frame_ =
        frame.convertToFormat(frame.hasAlphaChannel() ? QImage::Format_ARGB32_Premultiplied : QImage::Format_RGB32);
  update();
}

void CameraHud::clear_frame() {
  frame_ = QImage();
  update();
}

void CameraHud::set_no_camera_reason(const QString& reason) {
  no_camera_reason_ = reason;
  if (!has_frame()) update();
}

void CameraHud::set_state(const HudState& state) {
  state_ = state;
  update();
}

QString CameraHud::mode_indicator_text() const {
  return state_.autonomous ? QStringLiteral("AUTO") : QStringLiteral("MANUAL");
}

QRectF CameraHud::image_rect() const {
  if (frame_.isNull() || width() <= 0 || height() <= 0) return {};
  const double fw = frame_.width();
  const double fh = frame_.height();
  const double s = std::min(width() / fw, height() / fh);
  const double w = fw * s;
  const double h = fh * s;
  return {(width() - w) / 2.0, (height() - h) / 2.0, w, h};
}

QPointF CameraHud::widget_to_image(QPointF widget_pt) const {
  const QRectF r = image_rect();
  if (r.isEmpty()) return widget_pt;
  const double s = r.width() / frame_.width();
  return (widget_pt - r.topLeft()) / s - QPointF(0.5, 0.5);
}

QPointF CameraHud::image_to_widget(QPointF image_px) const {
  const QRectF r = image_rect();
  if (r.isEmpty()) return image_px;
  const double s = r.width() / frame_.width();
  return r.topLeft() + (image_px + QPointF(0.5, 0.5)) * s;
}

int CameraHud::object_at(QPointF image_px) const {
  int best_id = -1;
  double best = std::numeric_limits<double>::infinity();
  for (const HudObject& o : state_.objects) {
    const QPolygonF box(QList<QPointF>(o.corners_px.begin(), o.corners_px.end()));
    const double d = QLineF(image_px, o.centroid_px).length();
    const bool hit = d <= kSnapRadiusPx || box.containsPoint(image_px, Qt::OddEvenFill);
    if (hit && d < best) {
      best = d;
      best_id = o.id;
    }
  }
  return best_id;
}

void CameraHud::mousePressEvent(QMouseEvent* event) {
  const QRectF r = image_rect();
  // The clicked widget pixel, taken at its centre.
  const QPointF pixel(std::floor(event->position().x()) + 0.5, std::floor(event->position().y()) + 0.5);
  if (event->button() != Qt::LeftButton || r.isEmpty() || !r.contains(pixel)) {
    QWidget::mousePressEvent(event);  // ignored: nothing to target
    return;
  }
  event->accept();
  setFocus(Qt::MouseFocusReason);
  QPointF image_px = widget_to_image(pixel);
  image_px.setX(std::clamp(image_px.x(), -0.5, frame_.width() - 0.5));
  image_px.setY(std::clamp(image_px.y(), -0.5, frame_.height() - 0.5));
  emit target_requested(image_px, object_at(image_px));
}

// What one paint lays out: the rectangles, the size scale and the margin.
struct HudLayout {
  QRectF widget_r;
  QRectF img_r;  // empty without a frame
  // Indicators are laid out on the frame (they stay over the video when
  // letterboxed), or on the whole widget without one.
  QRectF R;
  double k = 1.0;   // scale of sizes and fonts
  double m = 12.0;  // margin
  QFont base;
  bool live() const { return !img_r.isEmpty(); }
};

void CameraHud::paintEvent(QPaintEvent* /*event*/) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.setRenderHint(QPainter::TextAntialiasing);

  HudLayout l;
  l.widget_r = QRectF(0, 0, width(), height());
  l.img_r = image_rect();
  l.R = l.live() ? l.img_r : l.widget_r;
  l.k = std::clamp(l.R.height() / 600.0, 0.55, 2.0);
  l.m = 12.0 * l.k;
  l.base = font();

  if (l.live()) {
    p.fillRect(l.widget_r, opaque(kLetterboxColour));
    p.setRenderHint(QPainter::SmoothPixmapTransform);
    p.drawImage(l.img_r, frame_);
    // On the video: objects, target, yaw line, reticle, distances.
    draw_objects(p, l);
    draw_target(p, l);
    draw_yaw_selection(p, l);
    draw_reticle_and_distances(p, l);
  } else {
    draw_no_camera(p, l);
  }
  draw_mode_indicator(p, l);
  draw_badges(p, l);
  const QRectF bottom_left = draw_speed_and_roll(p, l);
  const QRectF bottom_right = draw_control_mode(p, l);
  draw_prompt(p, l, bottom_left, bottom_right);
  draw_motion_note(p, l);
  if (state_.estop) draw_estop(p, l);  // over everything
}

void CameraHud::draw_no_camera(QPainter& p, const HudLayout& l) const {
  const QRectF& widget_r = l.widget_r;
  p.fillRect(widget_r, opaque(kNoCameraColour));
  const QPointF c = widget_r.center();
  // Camera icon, struck through.
  const double ik = std::clamp(widget_r.height() / 600.0, 0.5, 2.0);
  const QRectF body(c.x() - 46 * ik, c.y() - 120 * ik, 92 * ik, 60 * ik);
  p.setBrush(Qt::NoBrush);
  p.setPen(QPen(kDimText, 4 * ik, Qt::SolidLine, Qt::RoundCap, Qt::RoundJoin));
  p.drawRoundedRect(body, 8 * ik, 8 * ik);
  p.drawEllipse(body.center(), 17 * ik, 17 * ik);
  p.drawLine(QPointF(body.left() + 22 * ik, body.top()), QPointF(body.left() + 30 * ik, body.top() - 9 * ik));
  p.drawLine(QPointF(body.left() + 30 * ik, body.top() - 9 * ik), QPointF(body.right() - 30 * ik, body.top() - 9 * ik));
  p.drawLine(QPointF(body.right() - 30 * ik, body.top() - 9 * ik), QPointF(body.right() - 22 * ik, body.top()));
  p.setPen(QPen(opaque(kBadColour), 5 * ik, Qt::SolidLine, Qt::RoundCap));
  p.drawLine(QPointF(body.left() - 8 * ik, body.bottom() + 8 * ik),
             QPointF(body.right() + 8 * ik, body.top() - 16 * ik));

  const QFont big = hud_font(l.base, 58 * ik, true);
  const QFont small = hud_font(l.base, 19 * ik, false);
  p.setPen(kText);
  p.setFont(big);
  const QRectF title(widget_r.left(), c.y() - 45 * ik, widget_r.width(), 80 * ik);
  p.drawText(title, Qt::AlignHCenter | Qt::AlignVCenter, QStringLiteral("NO CAMERA"));
  if (!no_camera_reason_.isEmpty()) {
    p.setFont(small);
    p.setPen(kDimText);
    const QRectF reason(widget_r.left() + 40 * ik, title.bottom() + 4 * ik, widget_r.width() - 80 * ik, 60 * ik);
    p.drawText(reason, Qt::AlignHCenter | Qt::AlignTop | Qt::TextWordWrap, no_camera_reason_);
  }
}

namespace {

// An object's label above its box `b` (below the top edge when there is no
// room above), on a `panel` backing.
void label_above(QPainter& p, const HudLayout& l, const QRectF& b, const QString& text, const QColor& colour,
                 const QColor& panel = kPanel) {
  const QFont label_font = hud_font(l.base, 13 * l.k, true);
  const QPointF anchor(b.center().x(), std::max(l.R.top() + 2.0, b.top() - 4 * l.k));
  const QFontMetricsF fm(label_font);
  const double h = fm.height() + 4 * l.k;
  Qt::Alignment a = Qt::AlignHCenter | Qt::AlignBottom;
  if (anchor.y() - h < l.R.top()) a = Qt::AlignHCenter | Qt::AlignTop;
  text_panel(p, anchor, a, text, label_font, colour, panel, 4 * l.k);
}

}  // namespace

QPolygonF CameraHud::box_of(const HudObject& o) const {
  QPolygonF poly;
  for (const QPointF& c : o.corners_px) poly << image_to_widget(c);
  return poly;
}

void CameraHud::draw_objects(QPainter& p, const HudLayout& l) const {
  const int target_id = state_.target ? state_.target->id : -1;
  for (const HudObject& o : state_.objects) {
    const QPolygonF poly = box_of(o);
    halo_polygon(p, poly, opaque(kObjectColour), 1.6 * l.k);
    if (o.id != target_id || !state_.target)
      label_above(p, l, poly.boundingRect(), object_label(o), opaque(kObjectColour));
  }
}

void CameraHud::draw_target(QPainter& p, const HudLayout& l) const {
  if (!state_.target) return;
  const double k = l.k;
  const HudObject& t = *state_.target;
  const QPolygonF poly = box_of(t);
  halo_polygon(p, poly, opaque(kTargetColour), 4.0 * k);
  // Grasp line: through the centroid along the finger closing direction,
  // with finger marks at its ends: where the open fingers come down when
  // known, else a little beyond the box.
  const double scale = l.img_r.width() / frame_.width();
  const QPointF c = image_to_widget(t.centroid_px);
  const QPointF d = screen_dir(t.grasp_angle_deg * kPi / 180.0);
  double half = 0;
  if (t.finger_px) {
    half = QLineF((*t.finger_px)[0], (*t.finger_px)[1]).length() / 2.0 * scale;
  } else {
    for (const QPointF& corner : t.corners_px) half = std::max(half, QLineF(corner, t.centroid_px).length());
    half = half * scale + 14 * k;
  }
  const QPointF n(-d.y(), d.x());
  halo_line(p, QLineF(c - d * half, c + d * half), opaque(kGraspColour), 3.0 * k);
  for (const double e : {-1.0, 1.0}) {
    const QPointF end = c + d * (half * e);
    halo_line(p, QLineF(end - n * 9 * k, end + n * 9 * k), opaque(kGraspColour), 3.0 * k);
  }
  p.setPen(Qt::NoPen);
  p.setBrush(opaque(kTargetColour));
  p.drawEllipse(c, 3.5 * k, 3.5 * k);
  QString label = QStringLiteral("TARGET") + (t.id > 0 ? QStringLiteral(" #%1").arg(t.id) : QString()) +
                  QStringLiteral("  %1\u00b0").arg(t.grasp_angle_deg, 0, 'f', 0);
  if (t.height_m && std::isfinite(*t.height_m)) label += QStringLiteral("  %1 cm").arg(*t.height_m * 100.0, 0, 'f', 1);
  // Above the box and the grasp line, so that neither hides the label; on
  // an opaque panel, since in clutter a neighbour's label often lies under it.
  QPolygonF all = poly;
  all << c - d * half << c + d * half;
  label_above(p, l, all.boundingRect().adjusted(0, -4 * k, 0, 0), label, opaque(kTargetColour),
              QColor(kPanel.red(), kPanel.green(), kPanel.blue()));
}

void CameraHud::draw_yaw_selection(QPainter& p, const HudLayout& l) const {
  if (!state_.yaw_selection_rad || !finite(*state_.yaw_selection_rad)) return;
  const double k = l.k;
  const QPointF centre = l.img_r.center();
  const QPointF d = screen_dir(*state_.yaw_selection_rad);
  const double half = 0.42 * std::min(l.R.width(), l.R.height());
  const QPointF n(-d.y(), d.x());
  halo_line(p, QLineF(centre - d * half, centre + d * half), opaque(kYawColour), 4.0 * k);
  for (const double e : {-1.0, 1.0}) {  // finger marks: the gripper closes along the line
    const QPointF end = centre + d * (half * e);
    halo_line(p, QLineF(end - n * 11 * k, end + n * 11 * k), opaque(kYawColour), 4.0 * k);
  }
  // Label past the upper end of the line.
  const QPointF upper = (d.y() <= 0 ? centre + d * half : centre - d * half);
  const QPointF out = unit(upper - centre);
  const QPointF anchor = upper + out * 8 * k;
  const double deg = *state_.yaw_selection_rad * 180.0 / kPi;
  Qt::Alignment a = Qt::AlignBottom | (out.x() >= 0.3    ? Qt::AlignLeft
                                       : out.x() <= -0.3 ? Qt::AlignRight
                                                         : Qt::AlignHCenter);
  text_panel(p, anchor + out * 6 * k, a, QStringLiteral("YAW %1\u00b0").arg(deg, 0, 'f', 0),
             hud_font(l.base, 16 * k, true), opaque(kYawColour), kPanel, 5 * k);
}

void CameraHud::draw_reticle_and_distances(QPainter& p, const HudLayout& l) const {
  const double k = l.k;
  const double m = l.m;
  const QRectF& R = l.R;
  const QPointF centre = l.img_r.center();
  // Targeting reticle: ring, four ticks with a gap, centre dot.
  const double rr = 26 * k;
  const QColor ret = opaque(kReticleColour);
  p.setBrush(Qt::NoBrush);
  p.setPen(QPen(kHalo, 2.0 * k + 3.0));
  p.drawEllipse(centre, rr, rr);
  p.setPen(QPen(ret, 2.0 * k));
  p.drawEllipse(centre, rr, rr);
  for (const QPointF& d : {QPointF(1, 0), QPointF(-1, 0), QPointF(0, 1), QPointF(0, -1)})
    halo_line(p, QLineF(centre + d * (rr * 0.4), centre + d * (rr * 1.5)), ret, 2.0 * k);
  p.setPen(QPen(kHalo, 1.5));
  p.setBrush(ret);
  p.drawEllipse(centre, std::max(2.6, 3.0 * k), std::max(2.6, 3.0 * k));

  // Distances: centre under the reticle, left and right at the edges.
  const QFont dist_font = hud_font(l.base, 17 * k, true);
  text_panel(p, QPointF(centre.x(), centre.y() + rr * 1.5 + 8 * k), Qt::AlignHCenter | Qt::AlignTop,
             cm_text(state_.centre_m), dist_font, ret, kPanel, 6 * k);
  const double arrow_w = 10 * k;
  const QRectF lr =
      text_panel(p, QPointF(R.left() + m + arrow_w + 4 * k, R.center().y()), Qt::AlignLeft | Qt::AlignVCenter,
                 QStringLiteral("L ") + cm_text(state_.left_m), dist_font, kText, kPanel, 6 * k);
  arrow(p, QPointF(R.left() + m, lr.center().y()), arrow_w, -1, kText);
  const QRectF rrct =
      text_panel(p, QPointF(R.right() - m - arrow_w - 4 * k, R.center().y()), Qt::AlignRight | Qt::AlignVCenter,
                 QStringLiteral("R ") + cm_text(state_.right_m), dist_font, kText, kPanel, 6 * k);
  arrow(p, QPointF(R.right() - m, rrct.center().y()), arrow_w, +1, kText);
}

// AUTO / MANUAL, top left (fixed width so it does not jump when it changes).
void CameraHud::draw_mode_indicator(QPainter& p, const HudLayout& l) const {
  const double k = l.k;
  const QFont f = hud_font(l.base, 24 * k, true);
  const QFontMetricsF fm(f);
  const QRectF r(l.R.left() + l.m, l.R.top() + l.m, fm.horizontalAdvance(QStringLiteral("MANUAL")) + 32 * k,
                 fm.height() + 14 * k);
  p.setPen(QPen(QColor(0, 0, 0, 120), 1.5));
  p.setBrush(opaque(state_.autonomous ? kAutoColour : kManualColour));
  p.drawRoundedRect(r, 6 * k, 6 * k);
  p.setFont(f);
  p.setPen(state_.autonomous ? kText : kDarkText);
  p.drawText(r, Qt::AlignCenter, mode_indicator_text());
}

namespace {

// A status badge at the top right, its top at `top`; returns its bottom.
double badge(QPainter& p, const HudLayout& l, double top, const QString& label, bool ok, const QString& value) {
  const double k = l.k;
  const QFont f = hud_font(l.base, 14 * k, true);
  const QFontMetricsF fm(f);
  const double max_w = std::min(260 * k, l.R.width() * 0.4);
  const QString full = fm.elidedText(label + QStringLiteral("  ") + value, Qt::ElideRight, max_w - 20 * k);
  const QSizeF size(fm.horizontalAdvance(full) + 30 * k, fm.height() + 8 * k);
  const QRectF r(l.R.right() - l.m - size.width(), top, size.width(), size.height());
  p.setPen(QPen(QColor(0, 0, 0, 120), 1.0));
  p.setBrush(QColor::fromRgb(ok ? CameraHud::kOkColour : CameraHud::kBadColour));
  p.drawRoundedRect(r, r.height() / 2, r.height() / 2);
  // Status light.
  p.setPen(Qt::NoPen);
  p.setBrush(ok ? QColor(0xd9, 0xff, 0xdf) : QColor(0xff, 0xe0, 0xe0));
  p.drawEllipse(QPointF(r.left() + 11 * k, r.center().y()), 3.5 * k, 3.5 * k);
  p.setFont(f);
  p.setPen(kText);
  p.drawText(r.adjusted(18 * k, 0, -8 * k, 0), Qt::AlignCenter, full);
  return r.bottom();
}

}  // namespace

// Link and joystick badges, top right, with fps and image age under them.
void CameraHud::draw_badges(QPainter& p, const HudLayout& l) const {
  const double k = l.k;
  double y = l.R.top() + l.m;
  const QString link =
      state_.link_text.isEmpty() ? (state_.link_up ? QStringLiteral("UP") : QStringLiteral("DOWN")) : state_.link_text;
  y = badge(p, l, y, QStringLiteral("LINK"), state_.link_up, link) + 6 * k;
  const QString joy = state_.joystick_text.isEmpty()
                          ? (state_.joystick_connected ? QStringLiteral("OK") : QStringLiteral("NONE"))
                          : state_.joystick_text;
  y = badge(p, l, y, QStringLiteral("JOY"), state_.joystick_connected, joy) + 6 * k;

  const QString fps = state_.fps > 0 && finite(state_.fps) ? QString::number(state_.fps, 'f', 1) : QStringLiteral("--");
  const QString age = state_.image_age_s >= 0 && finite(state_.image_age_s)
                          ? QString::number(state_.image_age_s * 1000.0, 'f', 0) + QStringLiteral(" ms")
                          : QStringLiteral("--");
  text_panel(p, QPointF(l.R.right() - l.m, y), Qt::AlignRight | Qt::AlignTop, fps + QStringLiteral(" fps   age ") + age,
             hud_font(l.base, 13 * k, false), kText, kPanel, 5 * k);
}

namespace {

// Roll dial centred at `dc`: needle up = 0, clockwise positive.
void roll_dial(QPainter& p, QPointF dc, double dial_r, double roll_rad, double k) {
  p.setBrush(QColor(255, 255, 255, 20));
  p.setPen(QPen(kDimText, 1.5 * k));
  p.drawEllipse(dc, dial_r, dial_r);
  for (int i = 0; i < 12; ++i) {
    const double a = i * kPi / 6;
    const QPointF d(std::sin(a), -std::cos(a));
    const double inner = (i % 3 == 0) ? dial_r * 0.72 : dial_r * 0.85;
    p.setPen(QPen(kDimText, (i % 3 == 0 ? 2.0 : 1.0) * k));
    p.drawLine(dc + d * inner, dc + d * dial_r);
  }
  if (!finite(roll_rad)) return;
  const QPointF d(std::sin(roll_rad), -std::cos(roll_rad));
  p.setPen(QPen(opaque(CameraHud::kReticleColour), 3.0 * k, Qt::SolidLine, Qt::RoundCap));
  p.drawLine(dc - d * (dial_r * 0.3), dc + d * (dial_r * 0.9));
  p.setPen(Qt::NoPen);
  p.setBrush(opaque(CameraHud::kReticleColour));
  p.drawEllipse(dc, 3 * k, 3 * k);
}

// A caption left and a value right on one line of the speed / roll panel.
void caption_row(QPainter& p, const QRectF& row, const QFont& cap, const QFont& val, const QString& caption,
                 const QString& value) {
  p.setFont(cap);
  p.setPen(kDimText);
  p.drawText(row, Qt::AlignLeft | Qt::AlignVCenter, caption);
  p.setFont(val);
  p.setPen(kText);
  p.drawText(row, Qt::AlignRight | Qt::AlignVCenter, value);
}

}  // namespace

// Speed bar and roll dial, bottom left; returns the panel.
QRectF CameraHud::draw_speed_and_roll(QPainter& p, const HudLayout& l) const {
  const double k = l.k;
  const QFont cap = hud_font(l.base, 11 * k, true);
  const QFont val = hud_font(l.base, 17 * k, true);
  const double dial_r = 25 * k;
  const QRectF r(l.R.left() + l.m, l.R.bottom() - l.m - 78 * k, 236 * k, 78 * k);
  panel(p, r, kPanel, 6 * k);
  const QPointF dc(r.left() + 12 * k + dial_r, r.center().y());
  roll_dial(p, dc, dial_r, state_.roll_rad, k);
  // Speed: number and bar; roll as a number under it.
  const double x0 = dc.x() + dial_r + 14 * k;
  const double w = r.right() - 12 * k - x0;
  const QFontMetricsF cfm(cap);
  const QFontMetricsF vfm(val);
  double y = r.top() + 8 * k;
  const QString speed =
      finite(state_.speed_mps) ? QString::number(std::abs(state_.speed_mps), 'f', 2) : QStringLiteral("--");
  caption_row(p, QRectF(x0, y, w, cfm.height()), cap, val, QStringLiteral("SPEED"), speed + QStringLiteral(" m/s"));
  y += std::max(cfm.height(), vfm.height()) + 3 * k;
  const QRectF bar(x0, y, w, 8 * k);
  p.setPen(Qt::NoPen);
  p.setBrush(QColor(255, 255, 255, 45));
  p.drawRoundedRect(bar, 3 * k, 3 * k);
  double frac = 0;
  if (finite(state_.speed_mps) && finite(state_.speed_limit_mps) && state_.speed_limit_mps > 0)
    frac = std::clamp(std::abs(state_.speed_mps) / state_.speed_limit_mps, 0.0, 1.0);
  if (frac > 0) {
    p.setBrush(frac >= 0.9 ? opaque(kManualColour) : opaque(kReticleColour));
    p.drawRoundedRect(QRectF(bar.left(), bar.top(), bar.width() * frac, bar.height()), 3 * k, 3 * k);
  }
  y = bar.bottom() + 6 * k;
  const QString roll = finite(state_.roll_rad) ? QStringLiteral("%1%2\u00b0")
                                                     .arg(state_.roll_rad > 0 ? QStringLiteral("+") : QString())
                                                     .arg(state_.roll_rad * 180.0 / kPi, 0, 'f', 0)
                                               : QStringLiteral("--");
  caption_row(p, QRectF(x0, y, w, cfm.height()), cap, val, QStringLiteral("ROLL"), roll);
  return r;
}

// Control-mode indicator, bottom right: caption and the mode / phase;
// returns the panel.
QRectF CameraHud::draw_control_mode(QPainter& p, const HudLayout& l) const {
  const double k = l.k;
  const QFont cap = hud_font(l.base, 11 * k, true);
  const QFont val = hud_font(l.base, 22 * k, true);
  const QFontMetricsF cfm(cap);
  const QFontMetricsF vfm(val);
  const QString caption = state_.autonomous ? QStringLiteral("AUTONOMOUS PHASE") : QStringLiteral("JOYSTICK CONTROLS");
  const QString value = vfm.elidedText(state_.mode_text.isEmpty() ? QStringLiteral("--") : state_.mode_text,
                                       Qt::ElideRight, l.R.width() * 0.4);
  const double w = std::max(cfm.horizontalAdvance(caption), vfm.horizontalAdvance(value)) + 34 * k;
  const double h = cfm.height() + vfm.height() + 14 * k;
  const QRectF r(l.R.right() - l.m - w, l.R.bottom() - l.m - h, w, h);
  panel(p, r, kPanel, 6 * k);
  p.setPen(Qt::NoPen);
  p.setBrush(opaque(state_.autonomous ? kAutoColour : kManualColour));
  p.drawRoundedRect(QRectF(r.left() + 6 * k, r.top() + 7 * k, 5 * k, r.height() - 14 * k), 2 * k, 2 * k);
  const QRectF text_r = r.adjusted(20 * k, 6 * k, -12 * k, -6 * k);
  p.setFont(cap);
  p.setPen(kDimText);
  p.drawText(QRectF(text_r.left(), text_r.top(), text_r.width(), cfm.height()), Qt::AlignLeft | Qt::AlignVCenter,
             caption);
  p.setFont(val);
  p.setPen(kText);
  p.drawText(QRectF(text_r.left(), text_r.top() + cfm.height() + 2 * k, text_r.width(), vfm.height()),
             Qt::AlignLeft | Qt::AlignVCenter, value);
  return r;
}

// The executive's prompt, bottom centre, between the two bottom panels (or
// above them when there is no room between).
void CameraHud::draw_prompt(QPainter& p, const HudLayout& l, const QRectF& bottom_left,
                            const QRectF& bottom_right) const {
  if (state_.prompt.isEmpty()) return;
  const double k = l.k;
  const double m = l.m;
  const QRectF& R = l.R;
  const QFont f = hud_font(l.base, 17 * k, true);
  const QFontMetricsF fm(f);
  const double pad = 10 * k;
  const double side = std::max(bottom_left.width(), bottom_right.width()) + 2 * m;
  double max_w = R.width() - 2 * side;
  double bottom = R.bottom() - m;
  // One line between the bottom panels when it fits; otherwise above them,
  // as wide as the view (wrapped only if it is still too long).
  if (fm.horizontalAdvance(state_.prompt) + 2 * pad > max_w) {
    max_w = R.width() - 2 * m;
    bottom = std::min(bottom_left.top(), bottom_right.top()) - m;
  }
  const QRectF bound =
      fm.boundingRect(QRectF(0, 0, max_w - 2 * pad, 1000 * k), Qt::AlignHCenter | Qt::TextWordWrap, state_.prompt);
  // Rounded up with a pixel to spare: drawn in exactly the measured width,
  // the text can wrap once more and lose its last line.
  const QSizeF size(std::ceil(bound.width()) + 2 * pad + 2, std::ceil(bound.height()) + pad);
  const QRectF r(R.center().x() - size.width() / 2, bottom - size.height(), size.width(), size.height());
  panel(p, r, QColor(8, 10, 14, 200), 6 * k);
  p.setFont(f);
  p.setPen(kText);
  p.drawText(r.adjusted(pad, pad / 2, -pad, -pad / 2), Qt::AlignCenter | Qt::TextWordWrap, state_.prompt);
}

QRectF CameraHud::motion_note_rect() const {
  const QRectF img_r = image_rect();
  const QRectF R = img_r.isEmpty() ? QRectF(0, 0, width(), height()) : img_r;
  const double h = std::max(40.0, 0.09 * R.height());
  return {R.left(), R.top() + 0.72 * R.height() - h / 2, R.width(), h};
}

// Why motion is zeroed: a kMotionNoteColour band with large dark text across
// the lower middle of the view, below the reticle where the operator looks,
// clear of the e-stop band (which covers the middle) and the bottom panels.
void CameraHud::draw_motion_note(QPainter& p, const HudLayout& l) const {
  if (state_.motion_note.isEmpty()) return;
  const QRectF band = motion_note_rect();
  p.setRenderHint(QPainter::Antialiasing, false);
  p.fillRect(band, opaque(kMotionNoteColour));
  p.fillRect(QRectF(band.left(), band.top(), band.width(), 2), kDarkText);
  p.fillRect(QRectF(band.left(), band.bottom() - 2, band.width(), 2), kDarkText);
  p.setRenderHint(QPainter::Antialiasing, true);
  const QFont f = hud_font(l.base, band.height() * 0.5, true);
  const QFontMetricsF fm(f);
  const QRectF text_r = band.adjusted(l.m, 0, -l.m, 0);
  p.setFont(f);
  p.setPen(kDarkText);
  p.drawText(text_r, Qt::AlignCenter, fm.elidedText(state_.motion_note, Qt::ElideRight, text_r.width()));
}

// A full-width band across the middle with "E-STOP", and a red frame round
// the widget.
void CameraHud::draw_estop(QPainter& p, const HudLayout& l) const {
  const QRectF& widget_r = l.widget_r;
  const double hk = std::clamp(widget_r.height() / 600.0, 0.55, 2.0);
  const double band_h = std::max(70.0, 0.18 * widget_r.height());
  const QRectF band(widget_r.left(), widget_r.center().y() - band_h / 2, widget_r.width(), band_h);
  p.setRenderHint(QPainter::Antialiasing, false);
  p.fillRect(band, opaque(kEstopColour));
  const double border = std::max(4.0, 6.0 * hk);
  p.setPen(Qt::NoPen);
  p.setBrush(opaque(kEstopColour));
  p.drawRect(QRectF(0, 0, widget_r.width(), border));
  p.drawRect(QRectF(0, widget_r.height() - border, widget_r.width(), border));
  p.drawRect(QRectF(0, 0, border, widget_r.height()));
  p.drawRect(QRectF(widget_r.width() - border, 0, border, widget_r.height()));
  p.setRenderHint(QPainter::Antialiasing, true);
  const QFont title = hud_font(l.base, band_h * 0.46, true);
  const QFont sub = hud_font(l.base, band_h * 0.14, true);
  const QFontMetricsF tfm(title);
  const QFontMetricsF sfm(sub);
  const double total = tfm.height() + sfm.height();
  const double y0 = band.center().y() - total / 2;
  p.setPen(Qt::white);
  p.setFont(title);
  p.drawText(QRectF(band.left(), y0, band.width(), tfm.height()), Qt::AlignCenter, QStringLiteral("E-STOP"));
  p.setFont(sub);
  p.drawText(QRectF(band.left(), y0 + tfm.height(), band.width(), sfm.height()), Qt::AlignCenter,
             QStringLiteral("ALL MOTION STOPPED"));
}

}  // namespace vap::ui
