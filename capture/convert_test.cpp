#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/camera.h"

namespace yubi {
namespace {

using Bytes = std::vector<uint8_t>;

TEST(ConvertToMono8Test, Mono8CopiesRowsAndDropsPadding) {
  // 3×2, stride 5: the two padding bytes of each row (0xEE) must not appear.
  const Bytes src = {1, 2, 3, 0xEE, 0xEE,  //
                     4, 5, 6, 0xEE, 0xEE};
  Bytes dst(6, 0);
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kMono8, src.data(), src.size(), 3, 2, 5, 8, dst.data()));
  EXPECT_EQ(dst, (Bytes{1, 2, 3, 4, 5, 6}));

  // Packed rows.
  const Bytes packed = {9, 8, 7, 6, 5, 4};
  ASSERT_TRUE(
      ConvertToMono8(PixelFormat::kMono8, packed.data(), packed.size(), 3, 2, 3, 8, dst.data()));
  EXPECT_EQ(dst, packed);
}

TEST(ConvertToMono8Test, Mono8ShortBuffersAreRefused) {
  const Bytes src(13, 1);
  Bytes dst(6, 0);
  // The last row needs no padding: 5 + 3 = 8 bytes are enough for 3×2 with stride 5.
  EXPECT_TRUE(ConvertToMono8(PixelFormat::kMono8, src.data(), 8, 3, 2, 5, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 7, 3, 2, 5, 8, dst.data()));
  // A stride shorter than a row.
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 13, 3, 2, 2, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 0, 3, 2, 3, 8, dst.data()));
}

TEST(ConvertToMono8Test, Mono16IsLittleEndianAndShifted) {
  // 2×2, stride 6 (2 padding bytes a row). Values 0x1234, 0xABCD, 0x00FF, 0xFFFF.
  const Bytes src = {0x34, 0x12, 0xCD, 0xAB, 0xEE, 0xEE,  //
                     0xFF, 0x00, 0xFF, 0xFF, 0xEE, 0xEE};
  Bytes dst(4, 0);
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kMono16, src.data(), src.size(), 2, 2, 6, 8, dst.data()));
  EXPECT_EQ(dst, (Bytes{0x12, 0xAB, 0x00, 0xFF}));
  // 12-bit data in 16-bit words: shift 4. Values above 0xFFF saturate instead of wrapping.
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kMono16, src.data(), src.size(), 2, 2, 6, 4, dst.data()));
  EXPECT_EQ(dst, (Bytes{0xFF, 0xFF, 0x0F, 0xFF}));
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kMono16, src.data(), src.size(), 2, 2, 6, 0, dst.data()));
  EXPECT_EQ(dst, (Bytes{0xFF, 0xFF, 0xFF, 0xFF}));
  const Bytes low = {0x80, 0x00, 0x10, 0x00};
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kMono16, low.data(), low.size(), 2, 1, 4, 0, dst.data()));
  EXPECT_EQ(dst[0], 0x80);
  EXPECT_EQ(dst[1], 0x10);
}

TEST(ConvertToMono8Test, Mono16ShortBuffersAndBadShiftsAreRefused) {
  const Bytes src(12, 0);
  Bytes dst(4, 0);
  EXPECT_TRUE(ConvertToMono8(PixelFormat::kMono16, src.data(), 10, 2, 2, 6, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono16, src.data(), 9, 2, 2, 6, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono16, src.data(), 12, 2, 2, 3, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono16, src.data(), 12, 2, 2, 6, 16, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono16, src.data(), 12, 2, 2, 6, -1, dst.data()));
}

TEST(ConvertToMono8Test, YuyvKeepsTheLumaPlane) {
  // 4×2: Y0 U Y1 V Y2 U Y3 V per row, stride 10 (2 padding bytes).
  const Bytes src = {10, 0x80, 20, 0x70, 30, 0x60, 40, 0x50, 0xEE, 0xEE,  //
                     50, 0x01, 60, 0x02, 70, 0x03, 80, 0x04, 0xEE, 0xEE};
  Bytes dst(8, 0);
  ASSERT_TRUE(ConvertToMono8(PixelFormat::kYuyv, src.data(), src.size(), 4, 2, 10, 8, dst.data()));
  EXPECT_EQ(dst, (Bytes{10, 20, 30, 40, 50, 60, 70, 80}));
  EXPECT_TRUE(ConvertToMono8(PixelFormat::kYuyv, src.data(), 18, 4, 2, 10, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kYuyv, src.data(), 17, 4, 2, 10, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kYuyv, src.data(), src.size(), 4, 2, 7, 8, dst.data()));
}

TEST(ConvertToMono8Test, MjpegDecodes) {
  const int w = 40, h = 24;
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(30));
  img(cv::Rect(8, 4, 16, 8)).setTo(cv::Scalar(230));
  Bytes jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 100}));
  Bytes dst(static_cast<size_t>(w) * h, 0);
  // The stride is meaningless for a compressed frame.
  ASSERT_TRUE(
      ConvertToMono8(PixelFormat::kMjpeg, jpeg.data(), jpeg.size(), w, h, 0, 8, dst.data()));
  const cv::Mat got(h, w, CV_8UC1, dst.data());
  EXPECT_LE(cv::norm(got, img, cv::NORM_INF), 8);  // lossy, but close
  EXPECT_NEAR(got.at<uint8_t>(0, 0), 30, 3);
  EXPECT_NEAR(got.at<uint8_t>(8, 16), 230, 3);

  // A flat image survives exactly.
  const cv::Mat flat(h, w, CV_8UC1, cv::Scalar(128));
  ASSERT_TRUE(cv::imencode(".jpg", flat, jpeg, {cv::IMWRITE_JPEG_QUALITY, 100}));
  ASSERT_TRUE(
      ConvertToMono8(PixelFormat::kMjpeg, jpeg.data(), jpeg.size(), w, h, 0, 8, dst.data()));
  EXPECT_EQ(cv::norm(got, flat, cv::NORM_INF), 0);
}

TEST(ConvertToMono8Test, BadMjpegIsRefused) {
  const int w = 40, h = 24;
  const cv::Mat img(h, w, CV_8UC1, cv::Scalar(90));
  Bytes jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", img, jpeg));
  Bytes dst(static_cast<size_t>(w) * h, 7);
  // Another size than the stream was configured for.
  EXPECT_FALSE(
      ConvertToMono8(PixelFormat::kMjpeg, jpeg.data(), jpeg.size(), w + 2, h, 0, 8, dst.data()));
  // Truncated, garbage, empty. (A truncated frame must not come back as the last good picture.)
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMjpeg, jpeg.data(), 40, w, h, 0, 8, dst.data()));
  const Bytes garbage(500, 0x5A);
  EXPECT_FALSE(
      ConvertToMono8(PixelFormat::kMjpeg, garbage.data(), garbage.size(), w, h, 0, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMjpeg, jpeg.data(), 0, w, h, 0, 8, dst.data()));
}

TEST(ConvertToMono8Test, BadArgumentsAreRefused) {
  const Bytes src(16, 0);
  Bytes dst(16, 0);
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, nullptr, 16, 4, 4, 4, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 16, 4, 4, 4, 8, nullptr));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 16, 0, 4, 4, 8, dst.data()));
  EXPECT_FALSE(ConvertToMono8(PixelFormat::kMono8, src.data(), 16, 4, -1, 4, 8, dst.data()));
}

}  // namespace
}  // namespace yubi
