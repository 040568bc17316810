// to_qimage (ui/image_convert.hpp): exact pixels for each supported type,
// ROIs with a padded stride, deep copy, errors.
#include "ui/image_convert.hpp"

#include <gtest/gtest.h>

#include <QImage>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

namespace {

using vap::ui::to_qimage;

TEST(ImageConvert, EmptyMatGivesNullImage) {
  EXPECT_TRUE(to_qimage(cv::Mat()).isNull());
  EXPECT_TRUE(to_qimage(cv::Mat(0, 5, CV_8UC3)).isNull());
}

TEST(ImageConvert, Bgr8ToRgb888ExactPixels) {
  cv::Mat bgr(2, 3, CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(10 + x), static_cast<uchar>(100 + y),
                                          static_cast<uchar>(200 + x + 10 * y));  // B, G, R
  const QImage img = to_qimage(bgr);
  ASSERT_FALSE(img.isNull());
  EXPECT_EQ(img.format(), QImage::Format_RGB888);
  EXPECT_EQ(img.width(), 3);
  EXPECT_EQ(img.height(), 2);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      EXPECT_EQ(img.pixel(x, y), qRgb(200 + x + 10 * y, 100 + y, 10 + x)) << "at " << x << "," << y;
      // The raw bytes are R, G, B.
      const uchar* p = img.constScanLine(y) + 3 * x;
      EXPECT_EQ(p[0], 200 + x + 10 * y);
      EXPECT_EQ(p[1], 100 + y);
      EXPECT_EQ(p[2], 10 + x);
    }
}

TEST(ImageConvert, Gray8ToGrayscale8ExactPixels) {
  cv::Mat gray(3, 5, CV_8UC1);
  for (int y = 0; y < gray.rows; ++y)
    for (int x = 0; x < gray.cols; ++x) gray.at<uchar>(y, x) = static_cast<uchar>(17 * x + 50 * y);
  const QImage img = to_qimage(gray);
  EXPECT_EQ(img.format(), QImage::Format_Grayscale8);
  ASSERT_EQ(img.size(), QSize(5, 3));
  for (int y = 0; y < gray.rows; ++y)
    for (int x = 0; x < gray.cols; ++x) {
      EXPECT_EQ(img.constScanLine(y)[x], 17 * x + 50 * y);
      const int v = 17 * x + 50 * y;
      EXPECT_EQ(img.pixel(x, y), qRgb(v, v, v));
    }
}

TEST(ImageConvert, Bgra8ToArgb32ExactPixelsAndAlpha) {
  cv::Mat bgra(2, 2, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = cv::Vec4b(1, 2, 3, 255);
  bgra.at<cv::Vec4b>(0, 1) = cv::Vec4b(40, 50, 60, 128);
  bgra.at<cv::Vec4b>(1, 0) = cv::Vec4b(255, 0, 0, 0);
  bgra.at<cv::Vec4b>(1, 1) = cv::Vec4b(7, 8, 9, 10);
  const QImage img = to_qimage(bgra);
  EXPECT_EQ(img.format(), QImage::Format_ARGB32);
  ASSERT_EQ(img.size(), QSize(2, 2));
  EXPECT_EQ(img.pixel(0, 0), qRgba(3, 2, 1, 255));
  EXPECT_EQ(img.pixel(1, 0), qRgba(60, 50, 40, 128));  // not premultiplied
  EXPECT_EQ(img.pixel(0, 1), qRgba(0, 0, 255, 0));
  EXPECT_EQ(img.pixel(1, 1), qRgba(9, 8, 7, 10));
}

TEST(ImageConvert, RoiWithPaddedStrideIsReadThroughItsStep) {
  // A 7x5 ROI of a 20x10 image: rows are 60 bytes apart, not 21; and a Mat
  // whose rows are padded to a stride it did not allocate itself.
  cv::Mat big(10, 20, CV_8UC3);
  for (int y = 0; y < big.rows; ++y)
    for (int x = 0; x < big.cols; ++x)
      big.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(x), static_cast<uchar>(y), static_cast<uchar>(x * y));
  const cv::Mat roi = big(cv::Rect(3, 2, 7, 5));
  ASSERT_FALSE(roi.isContinuous());
  const QImage img = to_qimage(roi);
  ASSERT_EQ(img.size(), QSize(7, 5));
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) {
      const int bx = x + 3;
      const int by = y + 2;
      EXPECT_EQ(img.pixel(x, y), qRgb(bx * by, by, bx)) << "at " << x << "," << y;
    }

  // Grey rows padded to 16 bytes for a width of 5 (external buffer).
  unsigned char buffer[3 * 16];
  for (int i = 0; i < 48; ++i) buffer[i] = static_cast<unsigned char>(i);
  const cv::Mat padded(3, 5, CV_8UC1, buffer, 16);
  ASSERT_FALSE(padded.isContinuous());
  const QImage gray = to_qimage(padded);
  ASSERT_EQ(gray.size(), QSize(5, 3));
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) EXPECT_EQ(gray.constScanLine(y)[x], 16 * y + x);

  // A BGRA ROI.
  cv::Mat big4(6, 9, CV_8UC4, cv::Scalar(1, 2, 3, 4));
  big4(cv::Rect(4, 1, 3, 2)).setTo(cv::Scalar(10, 20, 30, 40));
  const QImage img4 = to_qimage(big4(cv::Rect(4, 1, 3, 2)));
  ASSERT_EQ(img4.size(), QSize(3, 2));
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) EXPECT_EQ(img4.pixel(x, y), qRgba(30, 20, 10, 40));
}

TEST(ImageConvert, CopyOutlivesTheMat) {
  QImage img;
  const uchar* mat_data = nullptr;
  {
    cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(11, 22, 33));
    mat_data = bgr.data;
    img = to_qimage(bgr);
    bgr.setTo(cv::Scalar(0, 0, 0));  // overwriting the Mat does not change the QImage
    EXPECT_NE(img.constBits(), mat_data);
  }                                                      // the Mat's pixels are freed here
  cv::Mat other(4, 4, CV_8UC3, cv::Scalar(99, 99, 99));  // likely reuses the freed block
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(img.pixel(x, y), qRgb(33, 22, 11));

  cv::Mat gray(2, 2, CV_8UC1, cv::Scalar(77));
  const QImage g = to_qimage(gray);
  gray.setTo(cv::Scalar(0));
  EXPECT_EQ(g.pixel(1, 1), qRgb(77, 77, 77));
  cv::Mat bgra(2, 2, CV_8UC4, cv::Scalar(1, 2, 3, 4));
  const QImage a = to_qimage(bgra);
  bgra.release();
  EXPECT_EQ(a.pixel(0, 0), qRgba(3, 2, 1, 4));
}

void expect_throws_naming(const cv::Mat& m, const std::string& type_name) {
  try {
    (void)to_qimage(m);
    ADD_FAILURE() << "no exception for " << type_name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(type_name), std::string::npos) << e.what();
  }
}

TEST(ImageConvert, UnsupportedTypesThrowNamingTheType) {
  expect_throws_naming(cv::Mat(4, 4, CV_16UC1), "CV_16UC1");
  expect_throws_naming(cv::Mat(4, 4, CV_32FC1), "CV_32FC1");
  expect_throws_naming(cv::Mat(4, 4, CV_8UC2), "CV_8UC2");
  expect_throws_naming(cv::Mat(4, 4, CV_16UC3), "CV_16UC3");
  expect_throws_naming(cv::Mat(4, 4, CV_64FC4), "CV_64FC4");
  const int sizes[] = {2, 2, 2};
  expect_throws_naming(cv::Mat(3, sizes, CV_8UC1), "CV_8UC1");  // 3-D: "3 dimensions"
}

}  // namespace
