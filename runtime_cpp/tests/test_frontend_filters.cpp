// Image conditioning (pre-filter, noise-relative corner strength), the local flow-consistency
// check and drift-free anchored tracking, on images with known motion and known noise.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgproc.hpp>

#include "frontend_test_images.h"
#include "hvio/frontend/feature_detector.h"
#include "hvio/frontend/flow_consistency.h"
#include "hvio/frontend/frontend.h"
#include "hvio/frontend/image_filter.h"

using namespace hvio::frontend;
using hvio::frontend::testing::pinhole;
using hvio::frontend::testing::shifted;

namespace {

cv::Mat noiseImage(int w, int h, double mean, double sigma, unsigned seed) {
  cv::Mat f(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::NORMAL, mean, sigma);
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

cv::Mat texture(int w, int h, unsigned seed) {
  cv::Mat noise(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat t;
  cv::GaussianBlur(noise, t, cv::Size(0, 0), 2.0);
  cv::normalize(t, t, 30, 225, cv::NORM_MINMAX);
  cv::Mat out;
  t.convertTo(out, CV_8U);
  return out;
}

}  // namespace

TEST(FrontendFilter, NoiseGradientVarianceMatchesFilteredNoise) {
  for (double sigma : {0.0, 1.0, 1.5, 2.5}) {
    cv::Mat f(400, 400, CV_64F);
    cv::RNG rng(7);
    rng.fill(f, cv::RNG::NORMAL, 0.0, 1.0);
    cv::Mat g = f;
    if (sigma > 0) {
      const int k = 2 * static_cast<int>(std::ceil(3 * sigma)) + 1;
      cv::GaussianBlur(f, g, cv::Size(k, k), sigma, sigma, cv::BORDER_REFLECT_101);
    }
    double s2 = 0;
    int n = 0;
    for (int y = 20; y < 380; ++y)
      for (int x = 20; x < 380; ++x, ++n) {
        const double gx = 0.5 * (g.at<double>(y, x + 1) - g.at<double>(y, x - 1));
        s2 += gx * gx;
      }
    EXPECT_NEAR(s2 / n, noiseGradientVariance(sigma), 0.05 * noiseGradientVariance(sigma)) << "sigma " << sigma;
  }
}

TEST(FrontendFilter, CornerSnrSeparatesTextureFromNoise) {
  const double noise = 6.0, sigma = 1.5;
  const cv::Mat flat = gaussianPrefilter(noiseImage(200, 200, 128, noise, 3), sigma);
  const double var = noise * noise * noiseGradientVariance(sigma);
  double max_noise = 0;
  for (int y = 20; y < 180; y += 10)
    for (int x = 20; x < 180; x += 10) max_noise = std::max(max_noise, cornerSnr(flat, cv::Point2f(x, y), 3, var));
  EXPECT_LT(max_noise, 3.0);
  // A bright square's corner on the same noise
  cv::Mat sq = noiseImage(200, 200, 100, noise, 4);
  sq(cv::Rect(100, 100, 60, 60)) += cv::Scalar(60);
  EXPECT_GT(cornerSnr(gaussianPrefilter(sq, sigma), cv::Point2f(100, 100), 3, var), 10.0);
}

TEST(FrontendFilter, GateKeepsTheDetectorOffPureNoise) {
  const double noise = 6.0, sigma = 1.5;
  const cv::Mat img = noiseImage(320, 240, 128, noise, 5);
  DetectorOptions o;
  o.fast_threshold = 20;
  o.fast_threshold_min = 6;
  const auto ungated = detectFeatures(img, {}, o);
  EXPECT_GT(ungated.size(), 50u);  // FAST finds "corners" in noise
  CornerGate gate{gaussianPrefilter(img, sigma), noise * noise * noiseGradientVariance(sigma)};
  o.min_corner_snr = 3.0;
  EXPECT_LT(detectFeatures(img, {}, o, &gate).size(), 5u);
}

TEST(FrontendFlow, RejectsPointsThatDoNotMoveWithTheirNeighbours) {
  std::vector<cv::Point2f> from, to;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 10; ++x) {
      const cv::Point2f p(30.f + 50.f * x, 30.f + 50.f * y);
      from.push_back(p);
      to.push_back(p + cv::Point2f(0.5f + 0.004f * p.x, 3.f + 0.005f * p.y));  // smooth, perspective-like
    }
  const std::vector<size_t> stuck = {5, 33, 61};
  for (size_t i : stuck) to[i] = from[i];  // locked on something fixed to the camera
  to[47] += cv::Point2f(2.f, 2.f);         // a closer particle: more parallax
  std::vector<float> dev;
  const auto ok = flowConsistent(from, to, 8, 1.0, &dev);
  for (size_t i = 0; i < ok.size(); ++i) {
    const bool planted = i == 47 || std::find(stuck.begin(), stuck.end(), i) != stuck.end();
    EXPECT_EQ(ok[i], planted ? 0 : 1) << "point " << i << " deviation " << dev[i];
  }
  // A threshold growing with the neighbours' flow (~3.5 px here) lets the 2.8-px deviation pass.
  EXPECT_EQ(flowConsistent(from, to, 8, 1.0, nullptr, 1.0)[47], 1);
  // Too few points to compare: everything passes.
  EXPECT_EQ(flowConsistent({from[0], from[1]}, {to[0], to[1]}, 8, 1.0)[0], 1);
}

TEST(FrontendFlow, PipelineDropsTracksLockedOnAStaticPattern) {
  const int w = 320, h = 240;
  const cv::Mat tex = texture(w + 80, h + 80, 9);
  // Static bright specks (hot pixels / a pattern fixed to the camera) over a floor moving 2 px/frame.
  auto frame = [&](int k) {
    cv::Mat img = shifted(tex, 2.0 * k, 0.0)(cv::Rect(40, 40, w, h)).clone();
    for (int y = 30; y < h - 20; y += 80)
      for (int x = 30; x < w - 20; x += 80) cv::circle(img, cv::Point(x, y), 2, cv::Scalar(255), -1);
    return img;
  };
  // Worst distance of a continued track from where the floor took it.
  auto worstError = [&](double max_flow_deviation_px, int* continued) {
    FrontendOptions o;
    o.klt.max_flow_deviation_px = max_flow_deviation_px;
    Frontend fe(o, pinhole(w, h));
    std::map<std::int64_t, cv::Point2f> prev;
    double worst = 0;
    *continued = 0;
    for (int k = 0; k < 6; ++k) {
      const FrontendResult r = fe.processMono(1000000000 + k * 50000000, frame(k));
      std::map<std::int64_t, cv::Point2f> now;
      for (const auto& ob : r.features.obs) {
        now[ob.track_id] = ob.uv0;
        const auto it = prev.find(ob.track_id);
        if (it == prev.end()) continue;
        worst =
            std::max(worst, static_cast<double>(std::hypot(ob.uv0.x - it->second.x - 2.f, ob.uv0.y - it->second.y)));
        ++*continued;
      }
      prev = std::move(now);
    }
    return worst;
  };
  int n_off = 0, n_on = 0;
  EXPECT_GT(worstError(0.0, &n_off), 1.0);  // without the check some tracks stick to the specks
  EXPECT_LT(worstError(0.7, &n_on), 1.0);
  EXPECT_GT(n_on, n_off / 2);
}

TEST(FrontendAnchor, AnchoredTracksFollowSubpixelMotionWithoutDrift) {
  const int w = 320, h = 240;
  const cv::Mat tex = texture(w + 80, h + 80, 11);
  FrontendOptions o;
  o.klt.anchor_frames = 8;
  o.klt.prefilter_sigma_px = 1.0;
  Frontend fe(o, pinhole(w, h));
  std::map<std::int64_t, std::pair<int, cv::Point2f>> birth;
  FrontendResult r;
  const double dx = 0.37, dy = 0.21;  // px per frame
  for (int k = 0; k < 12; ++k) {
    cv::Mat img = shifted(tex, dx * k, dy * k)(cv::Rect(40, 40, w, h)).clone();
    cv::Mat n(h, w, CV_16S);
    cv::randn(n, 0, 2);
    cv::Mat noisy;
    cv::add(img, n, noisy, cv::noArray(), CV_8U);
    r = fe.processMono(1000000000 + k * 50000000, noisy);
    for (const auto& ob : r.features.obs) birth.emplace(ob.track_id, std::make_pair(k, ob.uv0));
    EXPECT_EQ(r.stats.rejected_anchor, 0) << "frame " << k;
  }
  int checked = 0;
  for (const auto& ob : r.features.obs) {
    const auto& [k0, p0] = birth.at(ob.track_id);
    if (k0 != 0) continue;
    const double ex = ob.uv0.x - (p0.x + dx * 11), ey = ob.uv0.y - (p0.y + dy * 11);
    EXPECT_LT(std::hypot(ex, ey), 0.25) << "track " << ob.track_id;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(FrontendFilter, HighpassRemovesLightFixedToTheCamera) {
  // Texture of small contrast under a strong smooth light fall-off (a lamp cone): after the
  // high-pass the fall-off is gone and the texture fills the grey range (mean 128, std 48).
  const int w = 320, h = 240;
  const cv::Mat tex = texture(w, h, 13);
  cv::Mat lit(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r2 = std::pow((x - w / 2.0) / w, 2) + std::pow((y - h / 2.0) / h, 2);
      lit.at<uchar>(y, x) = cv::saturate_cast<uchar>(60 + 120 * std::exp(-4 * r2) + 0.2 * (tex.at<uchar>(y, x) - 128));
    }
  const cv::Mat out = trackingImage(lit, 8);
  cv::Scalar mean, std;
  cv::meanStdDev(out, mean, std);
  EXPECT_NEAR(mean[0], 128, 3);
  EXPECT_NEAR(std[0], 48, 4);
  // The centre and the corners (120 grey levels apart before) now have the same local mean.
  const double centre = cv::mean(out(cv::Rect(w / 2 - 20, h / 2 - 20, 40, 40)))[0];
  const double corner = cv::mean(out(cv::Rect(20, 20, 40, 40)))[0];
  EXPECT_NEAR(centre, corner, 10);
}
