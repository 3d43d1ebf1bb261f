// KLT with the forward-backward check on textures with known motion, stereo on a plane of
// known depth, RANSAC with planted outliers, degenerate frames, weight and keyframes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "frontend_test_images.h"
#include "hvio/core/errors.h"
#include "hvio/frontend/feature_detector.h"
#include "hvio/frontend/frontend.h"
#include "hvio/frontend/keyframe_policy.h"
#include "hvio/frontend/klt_tracker.h"
#include "hvio/frontend/outlier_rejection.h"
#include "hvio/frontend/reliability_weight.h"
#include "hvio/frontend/stereo_matcher.h"

using namespace hvio::frontend;
using hvio::frontend::testing::pinhole;
using hvio::frontend::testing::shifted;

namespace {

// Smooth random texture, 8-bit (a blurred noise field, like a sandy seabed).
cv::Mat texture(int w, int h, unsigned seed, double blur = 2.0) {
  cv::Mat noise(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat t;
  cv::GaussianBlur(noise, t, cv::Size(0, 0), blur);
  cv::Mat big;
  cv::GaussianBlur(noise, big, cv::Size(0, 0), 4 * blur);
  t = t / 0.15 + big / 0.04;  // two scales, both visible
  cv::normalize(t, t, 20, 235, cv::NORM_MINMAX);
  cv::Mat out;
  t.convertTo(out, CV_8U);
  return out;
}

// Frame k of a camera moving right by 3 px/frame over `big`, with its right view 12 px on.
std::pair<cv::Mat, cv::Mat> movingStereoPair(const cv::Mat& big, int k, int w, int h) {
  return {big(cv::Rect(10 + 3 * k, 0, w, h)).clone(), big(cv::Rect(10 + 3 * k + 12, 0, w, h)).clone()};
}

}  // namespace

TEST(FrontendKlt, ForwardBackwardOnKnownShift) {
  const cv::Mat a = texture(320, 240, 7);
  const double dx = 2.6, dy = -1.7;
  const cv::Mat b = shifted(a, dx, dy);
  FrontendOptions o;
  const auto pts = detectFeatures(a, {}, o.detector);
  ASSERT_GT(pts.size(), 60u);
  const KltResult r =
      trackForwardBackward(buildPyramid(a, o.klt), buildPyramid(b, o.klt), pts, nullptr, o.klt, o.klt.max_fb_error_px);
  int ok = 0;
  std::vector<double> err;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!r.ok[i]) continue;
    ++ok;
    err.push_back(std::hypot(r.pts[i].x - (pts[i].x + dx), r.pts[i].y - (pts[i].y + dy)));
    EXPECT_LT(r.fb_error_px[i], 0.2f);
  }
  EXPECT_GT(ok, static_cast<int>(0.9 * pts.size()));
  std::sort(err.begin(), err.end());
  EXPECT_LT(err[err.size() / 2], 0.1);  // sub-pixel accuracy on a pure shift
  EXPECT_LT(err[static_cast<size_t>(0.95 * err.size())], 0.25);
}

TEST(FrontendKlt, UnrelatedImageFailsTheForwardBackwardCheck) {
  const cv::Mat a = texture(320, 240, 7), b = texture(320, 240, 99);
  FrontendOptions o;
  const auto pts = detectFeatures(a, {}, o.detector);
  const KltResult r =
      trackForwardBackward(buildPyramid(a, o.klt), buildPyramid(b, o.klt), pts, nullptr, o.klt, o.klt.max_fb_error_px);
  const int ok = static_cast<int>(std::count(r.ok.begin(), r.ok.end(), 1));
  EXPECT_LT(ok, static_cast<int>(0.2 * pts.size())) << "fb check should reject tracking into another scene";
}

TEST(FrontendDetector, BucketingSpreadsFeaturesAndKeepsDistance) {
  const cv::Mat a = texture(640, 480, 3);
  FrontendOptions o;
  const auto pts = detectFeatures(a, {}, o.detector);
  EXPECT_GE(static_cast<int>(pts.size()), o.detector.max_features * 9 / 10);
  EXPECT_LE(static_cast<int>(pts.size()), o.detector.max_features);
  std::vector<int> per_cell(o.detector.grid_cols * o.detector.grid_rows, 0);
  for (size_t i = 0; i < pts.size(); ++i) {
    const int cx = std::min(o.detector.grid_cols - 1, static_cast<int>(pts[i].x * o.detector.grid_cols / 640));
    const int cy = std::min(o.detector.grid_rows - 1, static_cast<int>(pts[i].y * o.detector.grid_rows / 480));
    ++per_cell[cy * o.detector.grid_cols + cx];
    for (size_t j = 0; j < i; ++j) {
      EXPECT_GE(std::hypot(pts[i].x - pts[j].x, pts[i].y - pts[j].y), o.detector.min_distance_px - 1e-3);
    }
  }
  EXPECT_EQ(std::count(per_cell.begin(), per_cell.end(), 0), 0) << "every cell of a textured image has features";
  // Existing features count against the budget.
  const auto more = detectFeatures(a, pts, o.detector);
  EXPECT_LE(static_cast<int>(pts.size() + more.size()), o.detector.max_features);
}

TEST(FrontendStereo, PlaneOfKnownDepthGivesItsDisparityAndDepth) {
  // Rectified pair (identical intrinsics, baseline 0.1 m along x): a fronto-parallel plane at
  // Z = 2 m has disparity fx * b / Z = 15 px.
  const int w = 320, h = 240;
  const cv::Mat left = texture(w, h, 11);
  const double Z = 2.0, disparity = 300.0 * 0.1 / Z;
  const cv::Mat right = shifted(left, -disparity, 0.0);
  const CameraModel l(pinhole(w, h)), r(pinhole(w, h, 0.1));
  StereoCalibration sc{l.calibration(), r.calibration()};
  FrontendOptions o;
  const auto pts = detectFeatures(left, {}, o.detector);
  for (double fb : {1.0, 0.0}) {  // with the right -> left check, and forward only (derivative-free right pyramid)
    o.stereo.max_fb_error_px = fb;
    const StereoMatches m = matchStereo(buildPyramid(left, o.klt), buildPyramid(right, o.klt, fb > 0), pts, l, r,
                                        sc.T_c0_c1().inverse(), o.stereo, o.klt);
    int ok = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (!m.ok[i]) continue;
      ++ok;
      if (m.uv1[i].x < o.klt.window_px) continue;  // the window leaves the right image
      EXPECT_NEAR(m.uv1[i].x, pts[i].x - disparity, 0.2);
      EXPECT_NEAR(m.uv1[i].y, pts[i].y, 0.2);
      EXPECT_NEAR(m.depth_m[i], Z, 0.05);
      EXPECT_LT(m.epipolar_px[i], 0.2f);
    }
    EXPECT_GT(ok, static_cast<int>(0.8 * pts.size())) << "stereo fb " << fb;
  }
  // A match off the epipolar line is measured as such.
  float epi = 0, depth = 0;
  epipolarCheck(l, r, sc.T_c0_c1().inverse(), {100, 100}, {85, 103}, &epi, &depth);
  EXPECT_NEAR(epi, 3.0f, 1e-3);
}

TEST(FrontendRansac, FindsPlantedOutliersWithAndWithoutRotationPrior) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.6, 0.6), z(2.0, 8.0), bad(-0.05, 0.05);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.3, -0.05, 0.1);
  std::vector<cv::Point2d> x0, x1;
  std::vector<bool> is_outlier;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p0(u(rng), u(rng), 1.0);
    const Eigen::Vector3d P = p0 * z(rng);
    Eigen::Vector3d P1 = R * P + t;
    cv::Point2d q1(P1.x() / P1.z(), P1.y() / P1.z());
    const bool out = i % 5 == 0;  // 20 % moving things
    if (out) q1 += cv::Point2d(bad(rng) + 0.03, bad(rng) - 0.03);
    x0.emplace_back(p0.x(), p0.y());
    x1.push_back(q1);
    is_outlier.push_back(out);
  }
  RansacOptions o;
  for (const Eigen::Matrix3d* prior : {static_cast<const Eigen::Matrix3d*>(nullptr), &R}) {
    const OutlierRejection rej = rejectOutliers(x0, x1, 300.0, o, prior);
    ASSERT_TRUE(rej.ran);
    int found = 0, false_alarm = 0;
    for (size_t i = 0; i < x0.size(); ++i) {
      if (is_outlier[i] && !rej.inlier[i]) ++found;
      if (!is_outlier[i] && !rej.inlier[i]) ++false_alarm;
    }
    EXPECT_GE(found, 32) << rej.model;       // of 40 (a few moved along their epipolar line)
    EXPECT_LE(false_alarm, 4) << rej.model;  // of 160
  }
}

TEST(FrontendWeight, FollowsTheM3Formula) {
  WeightOptions p;
  hvio::FeatureEvidence e;
  e.gradient_snr = 8.0f;
  e.track_length = 10.0f;
  const float w_good = handMadeWeight(e, false, p);
  const double expect =
      64.0 / (64.0 + p.snr_half * p.snr_half) * (1.0 - (1.0 - p.young_weight) * std::exp(-9.0 / p.length_scale_frames));
  EXPECT_NEAR(w_good, expect, 1e-6);
  e.fb_error_px = 0.4f;
  EXPECT_LT(handMadeWeight(e, false, p), w_good);
  e.fb_error_px = 0.0f;
  e.gradient_snr = 1.0f;
  EXPECT_LT(handMadeWeight(e, false, p), w_good);
  e.gradient_snr = 0.0f;
  EXPECT_FLOAT_EQ(handMadeWeight(e, false, p), static_cast<float>(p.w_min));
}

TEST(FrontendKeyframe, ParallaxTrackedFractionAndInterval) {
  KeyframeOptions o;
  KeyframePolicy k(o);
  std::vector<std::int64_t> ids = {1, 2, 3, 4, 5};
  std::vector<cv::Point2f> uv(5, cv::Point2f(100, 100));
  EXPECT_EQ(k.decide(1000, ids, uv).reason, "first");
  EXPECT_FALSE(k.decide(2000, ids, uv).is_keyframe);
  for (auto& p : uv) p.x += static_cast<float>(o.min_parallax_px + 1);
  EXPECT_EQ(k.decide(3000, ids, uv).reason, "parallax");
  std::vector<std::int64_t> few = {1, 9, 10, 11, 12};
  EXPECT_EQ(k.decide(4000, few, uv).reason, "tracked_fraction");
  EXPECT_EQ(k.decide(4000 + hvio::secondsToNs(o.max_interval_s), few, uv).reason, "interval");
}

TEST(FrontendPipeline, DegenerateFramesGiveZeroFeaturesAndAWarning) {
  const int w = 320, h = 240;
  Frontend fe(FrontendOptions{}, pinhole(w, h), pinhole(w, h, 0.1));
  const cv::Mat tex = texture(w, h, 1);
  hvio::TimeNs t = 1000000000;
  auto good = fe.processStereo(t, tex, shifted(tex, -10, 0));
  EXPECT_GT(good.features.obs.size(), 50u);
  EXPECT_TRUE(good.warnings.empty());
  cv::Mat noisy_black(h, w, CV_8U);
  cv::randu(noisy_black, 0, 3);  // a dark sensor's noise is not texture
  for (const cv::Mat& bad : {cv::Mat(h, w, CV_8U, cv::Scalar(0)), cv::Mat(h, w, CV_8U, cv::Scalar(255)),
                             cv::Mat(h, w, CV_8U, cv::Scalar(128)), noisy_black}) {
    t += 50000000;
    FrontendResult r;
    ASSERT_NO_THROW(r = fe.processStereo(t, bad, bad));
    EXPECT_TRUE(r.features.obs.empty());
    ASSERT_FALSE(r.warnings.empty());
    EXPECT_EQ(r.warnings[0].kind, hvio::frontend::WarningKind::kDegenerateFrame) << r.warnings[0].message();
    EXPECT_NE(r.warnings[0].message().find("degenerate frame"), std::string::npos) << r.warnings[0].message();
    ASSERT_NO_THROW(r = fe.processMono(t + 1, bad));
    EXPECT_TRUE(r.features.obs.empty());
    t += 1;
  }
  // Tracking resumes on the next good frame, with new track ids.
  auto again = fe.processStereo(t + 50000000, tex, shifted(tex, -10, 0));
  EXPECT_GT(again.features.obs.size(), 50u);
  EXPECT_GT(again.features.obs[0].track_id, good.features.obs.back().track_id);
  // Wrong size and time going backwards are input errors.
  EXPECT_THROW(fe.processMono(t + 100000000, cv::Mat(h / 2, w, CV_8U, cv::Scalar(0))), hvio::InputError);
  EXPECT_THROW(fe.processMono(1, tex), hvio::InputError);
}

TEST(FrontendPipeline, TracksLiveAcrossFramesWithEvidence) {
  const int w = 320, h = 240;
  Frontend fe(FrontendOptions{}, pinhole(w, h), pinhole(w, h, 0.1));
  const cv::Mat big = texture(w + 100, h, 2);
  std::vector<FrontendResult> out;
  for (int k = 0; k < 5; ++k) {
    const auto [left, right] = movingStereoPair(big, k, w, h);
    out.push_back(fe.processStereo(1000000000 + k * 50000000, left, right));
  }
  const auto& last = out.back().features;
  int long_tracks = 0, stereo = 0;
  for (const auto& o : last.obs) {
    EXPECT_GT(o.weight, 0.f);
    EXPECT_LE(o.weight, 1.f);
    EXPECT_LE(o.evidence.fb_error_px, FrontendOptions{}.klt.max_fb_error_px);
    if (o.evidence.track_length == 5.f) ++long_tracks;
    if (o.has_right) {
      ++stereo;
      if (o.uv1.x < FrontendOptions{}.klt.window_px) continue;  // window partly outside the image
      EXPECT_NEAR(o.uv1.x, o.uv0.x - 12.f, 0.3f);
      EXPECT_NEAR(o.evidence.stereo_residual_px, 0.f, 0.3f);
    }
    EXPECT_EQ(o.patch.rows, FrontendOptions{}.evidence.export_patch_px);
  }
  EXPECT_GT(long_tracks, static_cast<int>(last.obs.size() / 2));
  EXPECT_GT(stereo, static_cast<int>(last.obs.size() * 3 / 4));
  EXPECT_TRUE(out[0].features.is_keyframe);
}

TEST(FrontendPipeline, StereoOnlyWhereTheConsumerWantsIt) {
  // The pipeline asks for stereo on the estimator's keyframes only: skipped frames carry no
  // right observations, and the next matched frame still finds the true disparity from the
  // depth its tracks kept.
  const int w = 320, h = 240;
  Frontend fe(FrontendOptions{}, pinhole(w, h), pinhole(w, h, 0.1));
  const cv::Mat big = texture(w + 100, h, 2);
  std::vector<bool> asked_with;
  for (int k = 0; k < 6; ++k) {
    const auto [left, right] = movingStereoPair(big, k, w, h);
    const bool want = k == 0 || k == 5;
    const FrontendResult r = fe.processStereo(1000000000 + k * 50000000, left, right, nullptr, [&](bool kf) {
      asked_with.push_back(kf);
      return want;
    });
    ASSERT_EQ(asked_with.size(), static_cast<size_t>(k + 1));
    EXPECT_EQ(asked_with.back(), r.features.is_keyframe);
    EXPECT_EQ(r.stats.stereo_skipped, !want);
    int stereo = 0;
    for (const auto& o : r.features.obs) {
      stereo += o.has_right;
      if (o.has_right && o.uv1.x >= FrontendOptions{}.klt.window_px) EXPECT_NEAR(o.uv1.x, o.uv0.x - 12.f, 0.3f);
    }
    if (want) {
      EXPECT_GT(stereo, static_cast<int>(r.features.obs.size() * 3 / 4)) << "frame " << k;
    } else {
      EXPECT_EQ(stereo, 0) << "frame " << k;
    }
  }
}

TEST(FrontendPipeline, GyroRotationGoesWhereTheOptionsSay) {
  // Image content moving left by 6 px/frame (enough for an essential matrix), and the rotation that explains it (a pan
  // to the right: about -y of the x-right, y-down, z-forward camera). With ransac.use_rotation_prior alone, RANSAC fits
  // the translation given that rotation (2 points); without it the 5-point essential matrix, whether or not a rotation
  // is passed. The tracks survive either way.
  const int w = 320, h = 240;
  const cv::Mat big = texture(w + 100, h, 2);
  const double fx = pinhole(w, h).fx;
  const Eigen::Matrix3d R_pan = Eigen::AngleAxisd(-std::atan(6.0 / fx), Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (const bool ransac_prior : {false, true}) {
    FrontendOptions o;
    o.klt.imu_rotation_prior = false;
    o.ransac.use_rotation_prior = ransac_prior;
    Frontend fe(o, pinhole(w, h));
    FrontendResult r;
    for (int k = 0; k < 4; ++k) {
      r = fe.processMono(1000000000 + k * 50000000, movingStereoPair(big, 2 * k, w, h).first, &R_pan);
    }
    EXPECT_EQ(r.stats.ransac_model, ransac_prior ? "translation_given_rotation" : "essential");
    EXPECT_GT(r.stats.tracked, 60);
  }
}

TEST(FrontendStereo, TrackedForwardOnlyHoldsTracksToTheirDepth) {
  // Frames 0-2 with a disparity of 12 px, then frame 3 with 18 px (the right image moved: a
  // 33 % depth change no real scene makes between keyframes). With tracked_forward_only the
  // tracks that kept a depth are matched forward only and refused beyond max_depth_change;
  // without it, the backward check alone accepts the consistent but wrong match.
  const int w = 320, h = 240;
  const cv::Mat big = texture(w + 100, h, 2);
  for (const bool forward_only : {false, true}) {
    FrontendOptions o;
    o.stereo.tracked_forward_only = forward_only;
    o.stereo.max_depth_change = 0.2;
    Frontend fe(o, pinhole(w, h), pinhole(w, h, 0.1));
    FrontendResult r;
    for (int k = 0; k < 4; ++k) {
      const cv::Mat left = big(cv::Rect(10 + 3 * k, 0, w, h)).clone();
      const int disparity = k < 3 ? 12 : 18;
      const cv::Mat right = big(cv::Rect(10 + 3 * k + disparity, 0, w, h)).clone();
      r = fe.processStereo(1000000000 + k * 50000000, left, right);
      if (k < 3) EXPECT_GT(r.stats.stereo_matched, static_cast<int>(r.features.obs.size() * 3 / 4)) << "frame " << k;
    }
    int tracked_with_right = 0, tracked = 0;
    for (const auto& o2 : r.features.obs) {
      if (o2.evidence.track_length < 4.f || o2.uv0.x < o.klt.window_px + 18) continue;  // right window inside
      ++tracked;
      tracked_with_right += o2.has_right;
    }
    ASSERT_GT(tracked, 30);
    if (forward_only) {
      EXPECT_LT(tracked_with_right, tracked / 10) << "forward only";
    } else {
      EXPECT_GT(tracked_with_right, tracked * 3 / 4) << "with the backward check";
    }
  }
}
