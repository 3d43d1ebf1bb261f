// io/png_grey: the same grey image as OpenCV's decoder, bit for bit, on what recordings hold;
// the kinds it leaves to OpenCV left; broken files refused by name.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <random>

#include "hvio/core/errors.h"
#include "hvio/io/png_grey.h"

namespace {

// Noise over gradients and flat patches, so libpng's adaptive filter picks every filter type.
cv::Mat testImage(int channels, unsigned seed) {
  cv::Mat img(97, 131, CV_8UC(channels));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(0, 255);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      for (int c = 0; c < channels; ++c) {
        const int v = y < 30 ? noise(rng) : y < 60 ? (x * 2 + y + 40 * c) % 256 : (x / 16) * 30 % 256;
        img.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(v);
      }
    }
  }
  if (channels == 3) img(cv::Rect(0, 70, 40, 20)).setTo(cv::Scalar(90, 90, 90));  // r = g = b
  return img;
}

std::vector<std::uint8_t> encode(const cv::Mat& img, int level, int strategy = 0) {
  std::vector<std::uint8_t> png;
  cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
  return png;
}

}  // namespace

TEST(PngGrey, EqualsOpenCvsGreyDecodeBitForBit) {
  for (int channels : {1, 3}) {
    for (int level : {0, 1, 3, 9}) {
      for (int strategy : {0, 1, 2, 3}) {
        const auto png = encode(testImage(channels, 17u * level + strategy), level, strategy);
        const auto grey = hvio::io::decodePngGrey(png.data(), png.size(), "t.png");
        ASSERT_TRUE(grey.has_value()) << channels << " channels, level " << level;
        const cv::Mat reference = cv::imdecode(png, cv::IMREAD_GRAYSCALE);
        ASSERT_EQ(cv::norm(*grey, reference, cv::NORM_INF), 0.0)
            << channels << " channels, level " << level << ", strategy " << strategy;
      }
    }
  }
}

TEST(PngGrey, LeavesOtherKindsToOpenCv) {
  const cv::Mat rgb = testImage(3, 1);
  cv::Mat deep;
  rgb.convertTo(deep, CV_16U, 256);
  cv::Mat rgba;
  cv::cvtColor(rgb, rgba, cv::COLOR_BGR2BGRA);
  for (const cv::Mat& img : {deep, rgba}) {
    const auto png = encode(img, 3);
    EXPECT_FALSE(hvio::io::decodePngGrey(png.data(), png.size(), "t.png").has_value());
  }
  std::vector<std::uint8_t> jpeg;
  cv::imencode(".jpg", rgb, jpeg);
  EXPECT_FALSE(hvio::io::decodePngGrey(jpeg.data(), jpeg.size(), "t.jpg").has_value());
}

TEST(PngGrey, BrokenFilesAreRefusedByName) {
  auto png = encode(testImage(3, 2), 3);
  auto flipped = png;
  flipped[png.size() / 2] ^= 0x40;  // inside the image data: its chunk's CRC fails
  auto truncated = png;
  truncated.resize(png.size() - 100);
  for (const auto& bad : {flipped, truncated}) {
    try {
      hvio::io::decodePngGrey(bad.data(), bad.size(), "cam0/42.png");
      FAIL() << "no error";
    } catch (const hvio::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("cam0/42.png"), std::string::npos) << e.what();
    }
  }
}
