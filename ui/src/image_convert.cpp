#include "ui/image_convert.hpp"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace vap::ui {

namespace {

// A cv::Mat header over the QImage's own pixels (its bytesPerLine is the step),
// so OpenCV writes straight into the QImage: one copy, no temporary.
cv::Mat wrap(QImage& image, int type) {
  return cv::Mat(image.height(), image.width(), type, image.bits(), static_cast<std::size_t>(image.bytesPerLine()));
}

}  // namespace

QImage to_qimage(const cv::Mat& image) {
  if (image.empty()) return {};
  if (image.dims != 2) {
    throw std::invalid_argument("to_qimage: unsupported cv::Mat with " + std::to_string(image.dims) +
                                " dimensions of type " + cv::typeToString(image.type()) +
                                " (expected a 2-D CV_8UC1, CV_8UC3 or CV_8UC4)");
  }
  switch (image.type()) {
    case CV_8UC3: {
      QImage out(image.cols, image.rows, QImage::Format_RGB888);
      cv::Mat dst = wrap(out, CV_8UC3);
      cv::cvtColor(image, dst, cv::COLOR_BGR2RGB);  // dst has the right size and type: not reallocated
      return out;
    }
    case CV_8UC1: {
      QImage out(image.cols, image.rows, QImage::Format_Grayscale8);
      cv::Mat dst = wrap(out, CV_8UC1);
      image.copyTo(dst);
      return out;
    }
    case CV_8UC4: {
      // Format_ARGB32 is one 32-bit 0xAARRGGBB word per pixel, i.e. the bytes
      // B, G, R, A on a little-endian machine (OpenCV's BGRA) and A, R, G, B
      // on a big-endian one.
      QImage out(image.cols, image.rows, QImage::Format_ARGB32);
      cv::Mat dst = wrap(out, CV_8UC4);
#if Q_BYTE_ORDER == Q_LITTLE_ENDIAN
      image.copyTo(dst);
#else
      const int from_to[] = {0, 3, 1, 2, 2, 1, 3, 0};
      cv::mixChannels(&image, 1, &dst, 1, from_to, 4);
#endif
      return out;
    }
    default:
      throw std::invalid_argument("to_qimage: unsupported cv::Mat type " + cv::typeToString(image.type()) +
                                  " (expected CV_8UC1, CV_8UC3 or CV_8UC4)");
  }
}

}  // namespace vap::ui
