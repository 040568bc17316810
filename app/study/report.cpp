#include "study/report.hpp"

#include <QApplication>
#include <QAreaSeries>
#include <QChart>
#include <QGraphicsScene>
#include <QImage>
#include <QLegendMarker>
#include <QLineSeries>
#include <QPainter>
#include <QScatterSeries>
#include <QValueAxis>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace vap::study {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

// --- study.json ---------------------------------------------------------

// A number, or null when it is not finite (not run, no interval).
Json number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json interval(const RangeCi& ci) { return Json::array({number(ci.low), number(ci.high)}); }

Json optimum(int level) { return level >= 0 ? Json(level) : Json(nullptr); }

// Paths in study.json are relative to its folder, so the folder can be moved
// or archived whole; a relative path is taken as already relative to it.
std::string relative_to(const fs::path& folder, const std::string& path) {
  const fs::path p(path);
  if (!p.is_absolute()) return p.lexically_normal().generic_string();
  return p.lexically_normal().lexically_proximate(folder).generic_string();
}

Json relative_paths(const fs::path& folder, const std::vector<std::string>& paths) {
  Json out = Json::array();
  for (const auto& p : paths) out.push_back(relative_to(folder, p));
  return out;
}

// The keys of the vap-study/1 example first, in its order; then what
// the example leaves out (successes). A level without trials has no
// measurement: null, never a mean of 0.
Json level_json(const LevelResult& l) {
  const bool ran = l.trials > 0;
  const Json none = interval({NAN, NAN});
  return Json{{"level", l.level},
              {"autonomous", l.autonomous},
              {"predicted", number(l.predicted)},
              {"predicted_ci", interval(l.predicted_ci)},
              {"trials", l.trials},
              {"measured_mean", ran ? number(l.measured_mean) : Json(nullptr)},
              {"measured_ci", ran ? interval(l.measured_ci) : none},
              {"error_pct", ran ? number(l.error_pct) : Json(nullptr)},
              {"successes", l.successes},
              {"measured_sd", ran ? number(l.measured_sd) : Json(nullptr)}};
}

Json assumption_json(const AssumptionFinding& a) {
  return Json{{"module", a.module},     {"test", a.test},         {"p_value", number(a.p_value)},
              {"violated", a.violated}, {"testable", a.testable}, {"detail", a.detail}};
}

int validation_trials(const StudyResult& r) {
  int n = 0;
  for (const auto& l : r.levels) n += l.trials;
  return n;
}

// The average error exists only if some level was measured.
double mean_abs_error(const StudyResult& r) {
  const bool measured = std::any_of(r.levels.begin(), r.levels.end(), [](const auto& l) { return l.trials > 0; });
  return measured ? r.mean_abs_error_pct : NAN;
}

Json study_json(const StudyResult& r, const fs::path& folder) {
  Json levels = Json::array();
  for (const auto& l : r.levels) levels.push_back(level_json(l));
  Json assumptions = Json::array();
  for (const auto& a : r.assumptions) assumptions.push_back(assumption_json(a));
  // The example's keys in its order, then the rest of the study's record.
  return Json{
      {"format", r.format},
      {"task", r.task},
      {"mode", r.mode},
      {"seed", r.seed},
      {"estimated_task", relative_to(folder, r.estimated_task)},
      {"calibration",
       {{"sessions", relative_paths(folder, r.calibration_sessions)},
        {"trials", r.calibration_trials},
        {"mixed", r.calibration_mixed}}},
      {"levels", levels},
      {"predicted_optimum", optimum(r.predicted_optimum)},
      {"measured_optimum", optimum(r.measured_optimum)},
      {"mean_abs_error_pct", number(mean_abs_error(r))},
      {"sampling_error_pct", std::isfinite(mean_abs_error(r)) ? number(r.sampling_error_pct) : Json(nullptr)},
      {"trials_for_10pct", r.trials_for_10pct},
      {"predictions_inside_measured_ci", r.predictions_inside_measured_ci},
      {"protocol", r.protocol},
      {"profile", r.profile},
      {"restart_scene", r.restart_scene},
      {"quick", r.quick},
      {"validation", {{"sessions", relative_paths(folder, r.validation_sessions)}, {"trials", validation_trials(r)}}},
      {"assumptions", assumptions},
      {"estimation_warnings", r.estimation_warnings},
      {"complete", r.complete},
      {"stopped", r.stopped},
      {"elapsed_s", number(r.elapsed_s)},
      {"simulated_s", number(r.simulated_s)}};
}

// Writes the whole text or throws naming the path (a half-written report
// must not pass for a finished one).
void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << text;
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

// --- report.md ----------------------------------------------------------

std::string fixed(double value, const char* format = "%.1f") {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

std::string with_interval(double value, const RangeCi& ci) {
  if (!std::isfinite(value)) return "-";
  if (!std::isfinite(ci.low) || !std::isfinite(ci.high)) return fixed(value);
  return fixed(value) + " [" + fixed(ci.low) + ", " + fixed(ci.high) + "]";
}

std::string plan_text(const std::vector<std::string>& autonomous) {
  if (autonomous.empty()) return "all manual";
  std::string out;
  for (const auto& id : autonomous) out += (out.empty() ? "" : ", ") + id;
  return out;
}

// Markdown table cells cannot hold '|' or line breaks.
std::string cell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') {
      out += "\\|";
    } else {
      out += (c == '\n' || c == '\r') ? ' ' : c;
    }
  }
  return out;
}

std::string mode_text(const std::string& mode) {
  if (mode == "fast") return "fast (lockstep in one process, no ROS)";
  if (mode == "ros")
    return "ros (the station's core against vap-sim-robot over a private roscore; durations in the simulator's "
           "time, the control loop in real time, so not bit-reproducible)";
  return mode;
}

std::string count(long long n, const char* noun) { return std::to_string(n) + " " + noun + (n == 1 ? "" : "s"); }

// "" without mixed plans, else " (all manual, all autonomous and the mixed
// plans with autonomous: a, b; c)".
std::string mixed_plans_text(const std::vector<std::vector<std::string>>& mixed) {
  if (mixed.empty()) return "";
  std::string text = " (all manual, all autonomous and the mixed plans with autonomous: ";
  for (std::size_t i = 0; i < mixed.size(); ++i) {
    if (i > 0) text += "; ";
    for (std::size_t k = 0; k < mixed[i].size(); ++k) text += (k > 0 ? ", " : "") + mixed[i][k];
  }
  return text + ")";
}

void md_header(std::ostream& out, const StudyResult& r, const fs::path& folder) {
  out << "# Study: " << r.task << "\n\n";
  out << "- Format: " << r.format << "\n";
  out << "- Protocol: " << (r.protocol.empty() ? "-" : r.protocol) << "\n";
  out << "- Scene profile: " << (r.profile.empty() ? "-" : r.profile) << "\n";
  if (!r.restart_scene.empty())
    out << "- After a hard fault: " << (r.restart_scene == "new" ? "the scene laid out again" : "the same scene")
        << " (restart_scene: " << r.restart_scene << ")\n";
  out << "- Mode: " << mode_text(r.mode) << "\n";
  out << "- Seed: " << r.seed << (r.quick ? " (--quick)" : "") << "\n";
  out << "- Calibration: " << count(r.calibration_trials, "trial") << " in "
      << count(r.calibration_sessions.size(), "session") << mixed_plans_text(r.calibration_mixed)
      << "; estimated task: " << (r.estimated_task.empty() ? "-" : relative_to(folder, r.estimated_task)) << "\n";
  out << "- Validation: " << count(validation_trials(r), "trial") << " in "
      << count(r.validation_sessions.size(), "session") << "\n";
  out << "- Time: " << fixed(r.elapsed_s) << " s wall, " << fixed(r.simulated_s) << " s simulated\n\n";
  if (!r.complete) {
    out << "**Incomplete study**: stopped early (" << (r.stopped.empty() ? "no reason recorded" : r.stopped)
        << "). The tables show what ran; levels without trials were not validated.\n\n";
  }
}

// The layout of thesis tables 6.3 and 6.4, with each cost's 95% interval.
void md_levels(std::ostream& out, const StudyResult& r) {
  out << "## Predicted and measured cost per autonomy level\n\n";
  out << "| Level | Plan (autonomous subtasks) | Predicted (s) [95% CI] | Measured mean (s) [95% CI] "
         "| Trials | Successes | Error % |\n";
  out << "|---:|---|---:|---:|---:|---:|---:|\n";
  for (const auto& l : r.levels) {
    const bool ran = l.trials > 0;
    out << "| " << l.level << " | " << cell(plan_text(l.autonomous)) << " | "
        << with_interval(l.predicted, l.predicted_ci) << " | "
        << (ran ? with_interval(l.measured_mean, l.measured_ci) : "not run") << " | " << l.trials << " | "
        << l.successes << " | " << (ran ? fixed(l.error_pct, "%+.1f") : "-") << " |\n";
  }
  const double average = mean_abs_error(r);
  out << "\nError % = 100 (measured - predicted) / measured. Average absolute error: "
      << (std::isfinite(average) ? fixed(average) + "%" : "- (no level was measured)") << "\n\n";
  if (!std::isfinite(average)) return;
  int levels = 0;
  for (const auto& l : r.levels) levels += l.trials > 0 && std::isfinite(l.predicted) ? 1 : 0;
  out << "Sampling alone: with these trials and the spread of their durations, exact predictions would still "
         "be off by "
      << fixed(r.sampling_error_pct) << "% on average (sqrt(2/pi) standard errors of each measured mean, "
      << "relative to it); about " << r.trials_for_10pct << " trials per level would bring that to 10%. "
      << "Predictions inside the measured mean's 95% interval: " << r.predictions_inside_measured_ci << " of " << levels
      << ".\n\n";
}

const LevelResult* find_level(const StudyResult& r, int level) {
  for (const auto& l : r.levels) {
    if (l.level == level) return &l;
  }
  return nullptr;
}

std::string optimum_text(const LevelResult* l, double cost) {
  if (!l) return "none";
  return "level " + std::to_string(l->level) + " (" + fixed(cost) + " s)";
}

// Whether the two optima agree, and if not whether the predictions can tell
// them apart: the measured optimum's predicted cost inside the predicted
// optimum's interval means they cannot.
void md_optima(std::ostream& out, const StudyResult& r) {
  const LevelResult* predicted = find_level(r, r.predicted_optimum);
  const LevelResult* measured = find_level(r, r.measured_optimum);
  out << "## Optima\n\n";
  out << "- Predicted optimum: " << optimum_text(predicted, predicted ? predicted->predicted : 0.0) << "\n";
  out << "- Measured optimum: " << optimum_text(measured, measured ? measured->measured_mean : 0.0) << "\n";
  if (predicted && measured) {
    const RangeCi& ci = predicted->predicted_ci;
    const bool inside = measured->predicted >= ci.low && measured->predicted <= ci.high;
    if (predicted == measured) {
      out << "- The measured optimum is the predicted one.\n";
    } else {
      out << "- They differ; the measured optimum's predicted cost (" << fixed(measured->predicted) << " s) is "
          << (inside ? "inside" : "outside") << " the predicted optimum's 95% interval [" << fixed(ci.low) << ", "
          << fixed(ci.high) << "].\n";
    }
  }
  out << "\n";
}

void md_warnings(std::ostream& out, const StudyResult& r) {
  if (r.estimation_warnings.empty()) return;
  out << "## Estimation warnings\n\n";
  for (const std::string& w : r.estimation_warnings) out << "- " << w << "\n";
  out << "\n";
}

void md_assumptions(std::ostream& out, const StudyResult& r) {
  out << "## Model assumptions\n\n";
  if (r.assumptions.empty()) {
    out << "No assumption could be tested on these data.\n";
    return;
  }
  out << "| Module | Test | p | Result | Detail |\n|---|---|---:|---|---|\n";
  std::vector<std::string> broken;
  for (const auto& a : r.assumptions) {
    out << "| " << cell(a.module) << " | " << cell(a.test) << " | " << fixed(a.p_value, "%.3f") << " | "
        << (a.violated   ? "**violated**"
            : a.testable ? "holds"
                         : "not testable")
        << " | " << cell(a.detail) << " |\n";
    if (a.violated && std::find(broken.begin(), broken.end(), a.module) == broken.end()) broken.push_back(a.module);
  }
  out << "\n";
  if (broken.empty()) {
    out << "No module breaks the model's assumptions.\n";
  } else {
    out << "Modules that break the model's assumptions: " << plan_text(broken) << ".\n";
  }
}

// --- cost-curves.png ----------------------------------------------------

const QColor kPredicted{QRgb(kPredictedRgb)};
const QColor kMeasured{QRgb(kMeasuredRgb)};

bool finite_interval(const RangeCi& ci) { return std::isfinite(ci.low) && std::isfinite(ci.high); }

void hide_from_legend(QChart* chart, QAbstractSeries* series) {
  for (QLegendMarker* marker : chart->legend()->markers(series)) marker->setVisible(false);
}

// The predicted curve over its 95% band (one band between the intervals'
// bounds, drawn under the line).
void add_predicted(QChart* chart, const StudyResult& r) {
  auto* upper = new QLineSeries(chart);
  auto* lower = new QLineSeries(chart);
  auto* line = new QLineSeries();
  for (const auto& l : r.levels) {
    if (!std::isfinite(l.predicted)) continue;
    line->append(l.level, l.predicted);
    if (finite_interval(l.predicted_ci)) {
      upper->append(l.level, l.predicted_ci.high);
      lower->append(l.level, l.predicted_ci.low);
    }
  }
  auto* band = new QAreaSeries(upper, lower);
  band->setName(QStringLiteral("Predicted 95% CI"));
  QColor fill = kPredicted;
  fill.setAlpha(60);
  band->setBrush(fill);
  band->setPen(Qt::NoPen);
  chart->addSeries(band);
  line->setName(QStringLiteral("Predicted"));
  line->setPen(QPen(kPredicted, 3.0));
  line->setPointsVisible(true);
  chart->addSeries(line);
}

// The measured means with error bars (a vertical bar with caps per level).
void add_measured(QChart* chart, const StudyResult& r) {
  auto* line = new QLineSeries();
  line->setName(QStringLiteral("Measured mean"));
  line->setPen(QPen(kMeasured, 3.0, Qt::DashLine));
  line->setPointsVisible(true);
  bool first_bar = true;
  for (const auto& l : r.levels) {
    if (l.trials <= 0 || !std::isfinite(l.measured_mean)) continue;
    line->append(l.level, l.measured_mean);
    if (!finite_interval(l.measured_ci)) continue;
    const double x = l.level, cap = 0.08;
    auto* bar = new QLineSeries();
    *bar << QPointF(x - cap, l.measured_ci.low) << QPointF(x + cap, l.measured_ci.low) << QPointF(x, l.measured_ci.low)
         << QPointF(x, l.measured_ci.high) << QPointF(x - cap, l.measured_ci.high)
         << QPointF(x + cap, l.measured_ci.high);
    bar->setPen(QPen(kMeasured, 2.0));
    bar->setName(QStringLiteral("Measured 95% CI"));
    chart->addSeries(bar);
    if (!first_bar) hide_from_legend(chart, bar);
    first_bar = false;
  }
  chart->addSeries(line);
}

void add_optimum(QChart* chart, const QString& name, QScatterSeries::MarkerShape shape, const QColor& color,
                 const LevelResult* level, double cost) {
  if (!level || !std::isfinite(cost)) return;
  auto* marker = new QScatterSeries();
  marker->setName(name.arg(level->level));
  marker->setMarkerShape(shape);
  marker->setMarkerSize(26.0);
  marker->setColor(Qt::transparent);
  marker->setBorderColor(color);
  marker->setPen(QPen(color, 3.0));
  marker->setBrush(Qt::NoBrush);
  marker->append(level->level, cost);
  chart->addSeries(marker);
  // The legend's swatch would be as empty as the marker's inside.
  for (QLegendMarker* swatch : chart->legend()->markers(marker)) swatch->setBrush(color);
}

// The cost range of everything drawn. An interval from few trials can be
// far wider than the curves (a Beta posterior near 0 makes the plan's cost
// explode); the range stops at three times the highest curve point so the
// curves stay readable, and such a band is cut at the top.
std::pair<double, double> cost_range(const StudyResult& r) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, top = -lo;
  auto take = [&](std::initializer_list<double> values) {
    for (double v : values) {
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  };
  for (const auto& l : r.levels) {
    take({l.predicted, l.predicted_ci.low, l.predicted_ci.high});
    if (std::isfinite(l.predicted)) top = std::max(top, l.predicted);
    if (l.trials <= 0) continue;
    take({l.measured_mean, l.measured_ci.low, l.measured_ci.high});
    if (std::isfinite(l.measured_mean)) top = std::max(top, l.measured_mean);
  }
  if (lo > hi) return {0.0, 1.0};  // nothing to draw
  if (top > 0.0) hi = std::min(hi, 3.0 * top);
  const double pad = std::max(0.1 * (hi - lo), 0.5);
  return {std::max(0.0, lo - pad), hi + pad};
}

// Levels on x with integer ticks; cost on y over cost_range.
void add_axes(QChart* chart, const StudyResult& r) {
  int first = 0, last = 1;
  for (const auto& l : r.levels) first = std::min(first, l.level), last = std::max(last, l.level);
  const auto [lo, hi] = cost_range(r);
  auto* x = new QValueAxis();
  x->setRange(first - 0.3, last + 0.3);
  x->setTickType(QValueAxis::TicksDynamic);
  x->setTickAnchor(0.0);
  x->setTickInterval(1.0);
  x->setLabelFormat(QStringLiteral("%d"));
  x->setTitleText(QStringLiteral("Autonomy level (number of autonomous subtasks)"));
  auto* y = new QValueAxis();
  y->setRange(lo, hi);
  y->applyNiceNumbers();
  y->setLabelFormat(hi >= 100.0 ? QStringLiteral("%.0f") : QStringLiteral("%.1f"));
  y->setTitleText(QStringLiteral("Cost: trial time (s)"));
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  for (QAbstractSeries* s : chart->series()) s->attachAxis(x), s->attachAxis(y);
}

std::unique_ptr<QChart> cost_chart(const StudyResult& r) {
  auto chart = std::make_unique<QChart>();
  chart->setAnimationOptions(QChart::NoAnimation);
  chart->setBackgroundRoundness(0);
  QString title =
      QStringLiteral("Predicted and measured cost per autonomy level: %1").arg(QString::fromStdString(r.task));
  if (!r.profile.empty()) title += QStringLiteral(" (%1)").arg(QString::fromStdString(r.profile));
  if (!r.complete) title += QStringLiteral(" [incomplete]");
  chart->setTitle(title);
  chart->legend()->setAlignment(Qt::AlignBottom);
  add_predicted(chart.get(), r);
  add_measured(chart.get(), r);
  const LevelResult* predicted = find_level(r, r.predicted_optimum);
  const LevelResult* measured = find_level(r, r.measured_optimum);
  add_optimum(chart.get(), QStringLiteral("Predicted optimum: level %1"), QScatterSeries::MarkerShapeCircle, kPredicted,
              predicted, predicted ? predicted->predicted : NAN);
  add_optimum(chart.get(), QStringLiteral("Measured optimum: level %1"), QScatterSeries::MarkerShapeRotatedRectangle,
              kMeasured, measured, measured ? measured->measured_mean : NAN);
  add_axes(chart.get(), r);
  return chart;
}

}  // namespace

void write_study_json(const StudyResult& result, const std::string& path) {
  const fs::path folder = fs::absolute(fs::path(path)).parent_path();
  // Invalid UTF-8 in a name must not abort the write; it is replaced.
  write_text(path, study_json(result, folder).dump(2, ' ', false, Json::error_handler_t::replace) + "\n");
}

void write_report_md(const StudyResult& result, const std::string& path) {
  std::ostringstream out;
  md_header(out, result, fs::absolute(fs::path(path)).parent_path());
  md_levels(out, result);
  md_optima(out, result);
  md_assumptions(out, result);
  md_warnings(out, result);
  write_text(path, out.str());
}

void write_cost_curves_png(const StudyResult& result, const std::string& path) {
  if (!qobject_cast<QApplication*>(QCoreApplication::instance())) {
    throw std::runtime_error(path + ": drawing the cost curves needs a QApplication");
  }
  const QRectF area(0, 0, kCostCurvesWidth, kCostCurvesHeight);
  QGraphicsScene scene;
  QChart* chart = cost_chart(result).release();  // the scene owns it
  chart->setGeometry(area);
  scene.addItem(chart);
  QImage image(kCostCurvesWidth, kCostCurvesHeight, QImage::Format_ARGB32);
  image.fill(Qt::white);
  {
    QPainter painter(&image);
    painter.setRenderHint(QPainter::Antialiasing);
    scene.render(&painter, area, area);
  }
  if (!image.save(QString::fromStdString(path), "PNG")) {
    throw std::runtime_error(path + ": cannot write the PNG");
  }
}

}  // namespace vap::study
