// A blackout frame (near-black under gain: only sensor noise) is degenerate: no features.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/frontend/image_quality.h"

TEST(FrontendQuality, NoiseOnlyFrameIsDegenerateTexturedFrameIsNot) {
  hvio::frontend::QualityOptions q;
  cv::RNG rng(3);
  cv::Mat noise(480, 640, CV_8UC1);
  rng.fill(noise, cv::RNG::NORMAL, 13.0, 8.5);  // the simulator's blackout: mean 13, std 8.5
  const auto a = hvio::frontend::assessImage(noise, q, 250);
  EXPECT_TRUE(a.degenerate);
  EXPECT_NE(a.reason.find("no signal above noise"), std::string::npos) << a.reason;
  EXPECT_NEAR(a.noise_sigma, 8.5, 1.0);

  cv::Mat texture(480, 640, CV_8UC1);
  rng.fill(texture, cv::RNG::UNIFORM, 40, 200);
  cv::Mat smooth;
  cv::blur(texture, smooth, cv::Size(9, 9));  // spatial structure well above its noise
  cv::Mat noisy = smooth.clone();
  cv::Mat n(480, 640, CV_16SC1);
  rng.fill(n, cv::RNG::NORMAL, 0, 2.0);
  smooth.convertTo(noisy, CV_16SC1);
  noisy += n;
  noisy.convertTo(noisy, CV_8UC1);
  cv::Mat stretched;
  cv::normalize(noisy, stretched, 0, 255, cv::NORM_MINMAX);
  const auto b = hvio::frontend::assessImage(stretched, q, 250);
  EXPECT_FALSE(b.degenerate) << b.reason << " std " << b.std << " noise " << b.noise_sigma;
}
