// Writes a study's results: study.json (vap-study/1), report.md (the table of
// thesis tables 6.3/6.4 and the assumption checks) and cost-curves.png
// (predicted and measured cost per level with their intervals and both
// optima, drawn with Qt Charts offscreen).
//
// Values that are not finite (a level that was not run, an interval that
// needs two trials) are null in study.json and "-" in report.md; an optimum
// of -1 (none) is null.
#pragma once

#include <string>

#include "study/study_result.hpp"

namespace vap::study {

// Each throws std::runtime_error naming the path when it cannot write.
// Absolute paths in the result (sessions, estimated task) are written
// relative to the folder that holds study.json.
void write_study_json(const StudyResult& result, const std::string& path);
void write_report_md(const StudyResult& result, const std::string& path);
// Needs a QApplication (Qt Charts draws with Qt Widgets' graphics view;
// vap-study makes one on the offscreen platform); throws without one.
void write_cost_curves_png(const StudyResult& result, const std::string& path);

// The picture's size and its curves' colours (0xRRGGBB), so that a reader
// of the picture (and its test) knows what to look for.
inline constexpr int kCostCurvesWidth = 1000;
inline constexpr int kCostCurvesHeight = 600;
inline constexpr unsigned kPredictedRgb = 0x1f77b4;  // blue
inline constexpr unsigned kMeasuredRgb = 0xd62728;   // red

}  // namespace vap::study
