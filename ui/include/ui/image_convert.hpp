// cv::Mat to QImage: the one tested conversion of camera frames for display
// (conventions rule 7).
//
//   CV_8UC3 (BGR, OpenCV's order)  -> QImage::Format_RGB888
//   CV_8UC1 (grey)                 -> QImage::Format_Grayscale8
//   CV_8UC4 (BGRA, not premultiplied) -> QImage::Format_ARGB32 (pixel(x, y) is
//                                     qRgba(R, G, B, A) exactly)
//
// The result is a deep copy: it owns its pixels and stays valid after the Mat
// is released or overwritten. Mats that are not continuous (ROIs of a larger
// image, rows padded to a stride) are read row by row through their step.
// An empty Mat gives a null QImage (QImage::isNull()). Any other type, or a
// Mat with more than two dimensions, throws std::invalid_argument whose
// message names the type, e.g. "to_qimage: unsupported cv::Mat type CV_16UC1
// (expected CV_8UC1, CV_8UC3 or CV_8UC4)".
// Pure function: safe to call from any thread (QImage is not a widget).
#pragma once

#include <QImage>
#include <opencv2/core.hpp>

namespace vap::ui {

QImage to_qimage(const cv::Mat& image);

}  // namespace vap::ui
