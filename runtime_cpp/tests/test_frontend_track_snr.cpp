// The KLT conditioning gate (klt.min_track_snr): OpenCV's minimum eigenvalue as the tracker
// returns it, in grey levels^2 / px^2, and the gate dropping tracks whose window is noise in
// some direction while keeping those on texture.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "frontend_test_images.h"
#include "hvio/core/errors.h"
#include "hvio/frontend/frontend.h"
#include "hvio/frontend/klt_tracker.h"

using namespace hvio::frontend;
using hvio::frontend::testing::pinhole;
using hvio::frontend::testing::shifted;

namespace {

// 128 + A sin(w x) + A sin(w y): the mean squared gradient over whole periods is
// (A sin w)^2 / 2 along x and y as a central (or Scharr) difference sees it, cross term 0.
cv::Mat sinusoid(int w, int h, double A, double period_px) {
  cv::Mat img(h, w, CV_8U);
  const double om = 2.0 * M_PI / period_px;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(128.0 + A * std::sin(om * x) + A * std::sin(om * y));
  return img;
}

cv::Mat addNoise(const cv::Mat& img, double sigma, unsigned seed) {
  cv::Mat n(img.size(), CV_16S);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat out;
  cv::add(img, n, out, cv::noArray(), CV_8U);
  return out;
}

}  // namespace

TEST(FrontendTrackSnr, MinEigenvalueIsTheMeanSquaredGradient) {
  KltOptions o;
  o.window_px = 21;
  o.pyramid_levels = 0;
  const double A = 40.0, P = 8.0;
  const cv::Mat a = sinusoid(200, 200, A, P);
  const Pyramid pa = buildPyramid(a, o), pb = buildPyramid(shifted(a, 0.5, 0.25), o);
  const std::vector<cv::Point2f> from{{100.f, 100.f}, {64.f, 120.f}};
  const KltResult r = trackForwardBackward(pa, pb, from, nullptr, o, 1.0);
  const double expected = std::pow(A * std::sin(2.0 * M_PI / P), 2) / 2.0;  // 400
  for (size_t i = 0; i < from.size(); ++i) {
    ASSERT_TRUE(r.ok[i]);
    // 21 px is not a whole number of 8-px periods: a few % off the infinite-window value.
    EXPECT_NEAR(r.min_eig[i], expected, 0.1 * expected) << "point " << i;
  }
  // A window with gradient along x only (stripes) has no information along y: lambda_min ~ 0.
  cv::Mat stripes(200, 200, CV_8U);
  for (int x = 0; x < 200; ++x) stripes.col(x).setTo(128.0 + A * std::sin(2.0 * M_PI * x / P));
  const Pyramid ps = buildPyramid(stripes, o);
  const KltResult rs = trackForwardBackward(ps, ps, {{100.f, 100.f}}, nullptr, o, 1.0);
  EXPECT_FALSE(rs.min_eig[0] >= 0.01 * expected);  // NaN: OpenCV's own (tiny) threshold failed it
}

TEST(FrontendTrackSnr, GateDropsTracksOnNoiseAndKeepsTexture) {
  const int w = 320, h = 240;
  // Left half: texture; right half: the same texture at 4 % of its contrast (silt). Noise
  // (sigma 3 grey levels) everywhere: the right half's windows are mostly noise.
  cv::Mat tex(h + 80, w + 80, CV_32F);
  cv::RNG rng(5);
  rng.fill(tex, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 2.0);
  cv::normalize(tex, tex, 40, 215, cv::NORM_MINMAX);
  cv::Mat weak = tex.colRange((w + 80) / 2, w + 80);
  weak = 128.0 + 0.04 * (weak - 128.0);
  cv::Mat tex8;
  tex.convertTo(tex8, CV_8U);
  auto frame = [&](int k) {
    return addNoise(shifted(tex8, 1.5 * k, 0.5 * k)(cv::Rect(40, 40, w, h)).clone(), 3.0, 100 + k);
  };
  auto run = [&](double min_track_snr, int* rejected, int* kept_left, int* kept_right) {
    FrontendOptions o;
    o.detector.min_corner_snr = 0.0;  // let the detector put corners on the noise too
    o.detector.fast_threshold = 8;
    o.detector.fast_threshold_min = 4;
    o.klt.prefilter_sigma_px = 1.0;
    o.klt.max_fb_error_px = 2.0;  // the gate, not the forward-backward check, is under test
    o.klt.min_track_snr = min_track_snr;
    Frontend fe(o, pinhole(w, h));
    *rejected = *kept_left = *kept_right = 0;
    for (int k = 0; k < 5; ++k) {
      const FrontendResult r = fe.processMono(1000000000 + k * 50000000, frame(k));
      if (k == 0) continue;
      *rejected += r.stats.rejected_snr;
      for (const auto& ob : r.features.obs) {
        if (ob.evidence.track_length < 2) continue;  // new this frame
        if (ob.uv0.x < w / 2 - 20) ++*kept_left;     // the boundary band moves with the floor
        if (ob.uv0.x > w / 2 + 20) ++*kept_right;
      }
    }
  };
  int rej_off, left_off, right_off, rej_on, left_on, right_on;
  run(0.0, &rej_off, &left_off, &right_off);
  run(4.0, &rej_on, &left_on, &right_on);
  std::printf("gate off: right %d left %d; on: right %d left %d rejected %d\n", right_off, left_off, right_on, left_on,
              rej_on);
  EXPECT_EQ(rej_off, 0);
  EXPECT_GT(right_off, 10) << "without the gate noise corners are tracked on the flat half";
  EXPECT_GT(rej_on, 10);
  EXPECT_LT(right_on, right_off / 4);
  EXPECT_GT(left_on, 0.8 * left_off) << "texture keeps its tracks";
}

TEST(FrontendTrackSnr, ConfigRejectsTheGateWithHighpass) {
  FrontendOptions o;
  o.klt.min_track_snr = 3.0;
  o.klt.highpass_px = 8;
  EXPECT_THROW(o.validate("test.yaml"), hvio::ConfigError);
  o.klt.highpass_px = 0;
  EXPECT_NO_THROW(o.validate("test.yaml"));
  o.klt.min_track_snr = -1.0;
  EXPECT_THROW(o.validate("test.yaml"), hvio::ConfigError);
}
