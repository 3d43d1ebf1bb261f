// Loop closure (docs/loop_closure.md): verification of a true revisit and refusal of a
// repetitive-texture match, the pose graph correcting a synthetic drift, the loop thread's
// queue (never blocking the caller, shutting down cleanly), and place recognition by bag of
// words (the vocabulary's scores, its file, a revisit found beyond the odometry radius).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "hvio/core/errors.h"
#include "hvio/loop/keyframe_features.h"
#include "hvio/loop/loop_closer.h"
#include "hvio/loop/loop_consistency.h"
#include "hvio/loop/loop_verifier.h"
#include "hvio/loop/pose_graph.h"
#include "hvio/loop/vocabulary.h"

using namespace hvio;
using namespace hvio::loop;

namespace {

constexpr double kTexelM = 0.002;  // floor texture resolution
constexpr int kFloorPx = 2500;     // 5 x 5 m of floor
constexpr double kBaselineM = 0.12;

frontend::CameraCalibration camera(double tx) {
  frontend::CameraCalibration c;
  c.name = tx == 0 ? "cam0" : "cam1";
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 400.0;
  c.cx = 319.5;
  c.cy = 239.5;
  c.T_b_c(0, 3) = tx;  // body = left camera
  return c;
}

StereoRig rig() { return {frontend::CameraModel(camera(0)), frontend::CameraModel(camera(kBaselineM))}; }

// A floor texture: random blobs, or one random 2.5-m section repeated (a pool's identical lanes,
// wider than the camera's 1.6-m footprint, so one view matches another section whole).
cv::Mat floorTexture(bool tiled, unsigned seed) {
  cv::theRNG().state = seed;
  const int tile_px = tiled ? kFloorPx / 2 : kFloorPx;
  cv::Mat tile(tile_px, tile_px, CV_32F);
  cv::randn(tile, 0.5, 0.25);
  cv::GaussianBlur(tile, tile, cv::Size(0, 0), 2.0);
  cv::Mat fine(tile_px, tile_px, CV_32F);
  cv::randn(fine, 0.0, 0.15);
  cv::GaussianBlur(fine, fine, cv::Size(0, 0), 0.8);
  tile += fine;
  cv::Mat floor;
  cv::repeat(tile, kFloorPx / tile_px, kFloorPx / tile_px, floor);
  floor.convertTo(floor, CV_8U, 255.0);
  return floor;
}

// The floor z = 0 (world origin at the texture's centre) seen by a pinhole at T_w_c.
cv::Mat render(const cv::Mat& floor, const gtsam::Pose3& T_w_c, const frontend::CameraCalibration& c) {
  cv::Mat map_x(c.height, c.width, CV_32F), map_y(c.height, c.width, CV_32F);
  const gtsam::Matrix3 R = T_w_c.rotation().matrix();
  const gtsam::Vector3 o = T_w_c.translation();
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const gtsam::Vector3 d = R * gtsam::Vector3((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0);
      const double s = d.z() < -1e-6 ? -o.z() / d.z() : -1.0;
      const gtsam::Vector3 X = o + s * d;
      map_x.at<float>(v, u) = s > 0 ? static_cast<float>(X.x() / kTexelM + kFloorPx / 2) : -1.f;
      map_y.at<float>(v, u) = s > 0 ? static_cast<float>(X.y() / kTexelM + kFloorPx / 2) : -1.f;
    }
  }
  cv::Mat out;
  cv::remap(floor, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

// Body (= left camera) 1 m above the floor looking down, at (x, y) with heading yaw.
gtsam::Pose3 downLooking(double x, double y, double yaw_rad) {
  const gtsam::Rot3 down(gtsam::Matrix3((gtsam::Matrix3() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished()));
  return gtsam::Pose3(gtsam::Rot3::Rz(yaw_rad) * down, gtsam::Point3(x, y, 1.0));
}

KeyframeFeatures keyframe(const cv::Mat& floor, const gtsam::Pose3& T_w_b, TimeNs t_ns) {
  const gtsam::Pose3 T_b_c1(gtsam::Rot3(), gtsam::Point3(kBaselineM, 0, 0));
  const cv::Mat left = render(floor, T_w_b, camera(0));
  const cv::Mat right = render(floor, T_w_b * T_b_c1, camera(kBaselineM));
  return extractKeyframeFeatures(t_ns, left, right, rig(), LoopOptions{});
}

LoopCheck verifyAndGate(const KeyframeFeatures& q, const KeyframeFeatures& m, const gtsam::Pose3& odom_q,
                        const gtsam::Pose3& odom_m, double path_m) {
  const LoopOptions o;
  LoopCheck c = verifyGeometry(q, m, matchToPoints(q, m), gtsam::Pose3(), 400.0, o);
  gateAgainstOdometry(odom_q, odom_m, path_m, o, &c);
  return c;
}

}  // namespace

TEST(LoopVerification, TrueRevisitIsAcceptedWithItsRelativePose) {
  const cv::Mat floor = floorTexture(false, 3);
  const gtsam::Pose3 T_w_m = downLooking(0.0, 0.0, 0.0);
  const gtsam::Pose3 T_w_q = downLooking(0.06, -0.04, 0.05);  // back 30 m of path later, slightly off
  const KeyframeFeatures m = keyframe(floor, T_w_m, 0), q = keyframe(floor, T_w_q, secondsToNs(60.0));
  EXPECT_GT(m.n_points, 150);
  // Odometry drifted 12 cm and 1 deg over the 30 m: well inside the gates.
  const gtsam::Pose3 drift(gtsam::Rot3::Rz(0.017), gtsam::Point3(0.1, 0.07, 0.0));
  const LoopCheck c = verifyAndGate(q, m, drift * T_w_q, T_w_m, 30.0);
  ASSERT_TRUE(c.ok) << c.reason << ": " << c.detail;
  EXPECT_GE(c.inliers, 100);
  const gtsam::Pose3 truth = T_w_q.between(T_w_m);
  EXPECT_LT((c.T_query_match.translation() - truth.translation()).norm(), 0.01);
  EXPECT_LT(gtsam::Rot3::Logmap(c.T_query_match.rotation().between(truth.rotation())).norm(), 0.005);
}

TEST(LoopVerification, RepetitiveTextureMatchATileOffIsRefusedByTheOdometryGate) {
  // Two places one section apart look the same: PnP finds a confident pose that is 2.5 m wrong.
  const cv::Mat floor = floorTexture(true, 5);
  const gtsam::Pose3 T_w_m = downLooking(-1.25, 0.0, 0.0), T_w_q = downLooking(1.25, 0.0, 0.0);
  const KeyframeFeatures m = keyframe(floor, T_w_m, 0), q = keyframe(floor, T_w_q, secondsToNs(20.0));
  LoopOptions o;
  LoopCheck c = verifyGeometry(q, m, matchToPoints(q, m), gtsam::Pose3(), 400.0, o);
  ASSERT_TRUE(c.ok) << "the tiles must fool the geometry alone: " << c.detail;
  EXPECT_LT(c.T_query_match.translation().norm(), 0.05);  // "the same place"
  gateAgainstOdometry(T_w_q, T_w_m, 5.0, o, &c);          // odometry knows they are 2.5 m apart
  EXPECT_FALSE(c.ok);
  EXPECT_EQ(c.reason, "translation") << c.detail;
}

TEST(LoopVerification, UnrelatedPlaceFindsTooFewInliers) {
  const cv::Mat floor = floorTexture(false, 7);
  const KeyframeFeatures m = keyframe(floor, downLooking(-1.5, -1.5, 0.0), 0);
  const KeyframeFeatures q = keyframe(floor, downLooking(1.5, 1.5, 0.0), secondsToNs(60.0));
  const LoopCheck c = verifyAndGate(q, m, downLooking(-1.5, -1.5, 0.0), downLooking(-1.5, -1.5, 0.0), 10.0);
  EXPECT_FALSE(c.ok);
  EXPECT_TRUE(c.reason == "matches" || c.reason == "inliers") << c.reason;
}

TEST(LoopVerification, TiltedLoopIsRefusedAgainstGravity) {
  const LoopOptions o;
  LoopCheck c;
  c.ok = true;
  c.T_query_match = gtsam::Pose3(gtsam::Rot3::Rx(0.1), gtsam::Point3(0, 0, 0));  // 5.7 deg of roll
  gateAgainstOdometry(gtsam::Pose3(), gtsam::Pose3(), 1.0, o, &c);
  EXPECT_FALSE(c.ok);
  EXPECT_EQ(c.reason, "tilt");
}

TEST(PoseGraph, LoopEdgeCorrectsASyntheticDrift) {
  // A 40-node circuit of 5 m radius; odometry's yaw drifts 0.1 deg and its x 5 mm per 0.79-m node
  // (within the odometry sigmas: 1 % and 0.2 deg per metre).
  LoopOptions o;
  PoseGraph graph(o);
  std::vector<gtsam::Pose3> truth;
  gtsam::Pose3 odom;
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * M_PI * i / 40;
    truth.emplace_back(gtsam::Rot3::Rz(a + M_PI / 2), gtsam::Point3(5 * std::cos(a), 5 * std::sin(a), 0));
    if (i == 0) {
      odom = truth[0];
    } else {
      const gtsam::Pose3 err(gtsam::Rot3::Rz(0.1 * M_PI / 180), gtsam::Point3(0.005, 0, 0));
      odom = odom * truth[i - 1].between(truth[i]) * err;
    }
    graph.addNode(secondsToNs(i), odom, i > 0 ? truth[i - 1].range(truth[i]) : 0.0);
  }
  const double before = (graph.estimate(39).translation() - truth[39].translation()).norm();
  graph.addLoop(39, 0, truth[39].between(truth[0]));  // the revisit, measured exactly
  ASSERT_TRUE(graph.optimise());
  const double after = (graph.estimate(39).translation() - truth[39].translation()).norm();
  EXPECT_GT(before, 0.3);
  EXPECT_LT(after, 0.1 * before) << "before " << before << " m, after " << after << " m";
  // Roll and pitch stay where the inertial estimate had them.
  EXPECT_LT(std::abs(graph.estimate(20).rotation().roll()), 1e-3);
  EXPECT_LT(std::abs(graph.estimate(20).rotation().pitch()), 1e-3);
}

TEST(LoopCloser, NeverBlocksTheCallerAndStopsCleanly) {
  const cv::Mat floor = floorTexture(false, 11);
  const cv::Mat left = render(floor, downLooking(0, 0, 0), camera(0));
  const cv::Mat right = render(floor, downLooking(kBaselineM, 0, 0), camera(kBaselineM));
  LoopOptions o;
  o.queue_capacity = 2;
  {
    LoopCloser closer(o, rig());
    double slowest_ms = 0;
    for (int i = 0; i < 40; ++i) {
      const gtsam::Pose3 T = downLooking(0.2 * i, 0, 0);
      closer.noteFrame(secondsToNs(i), T);
      const auto t0 = std::chrono::steady_clock::now();
      EXPECT_TRUE(closer.addKeyframe(secondsToNs(i), T, left, right));
      slowest_ms = std::max(slowest_ms,
                            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    const LoopResult r = closer.finish();
    EXPECT_EQ(r.counts.nodes, 40);                // every node joined the graph
    EXPECT_GT(r.counts.nodes_without_images, 0);  // the queue was full and the caller went on
    EXPECT_LE(r.counts.max_queue, 40u);
    EXPECT_EQ(r.frames_optimised.size(), 40u);
    EXPECT_TRUE(closer.finish().nodes.empty());  // a second finish is a no-op
    std::cout << "slowest addKeyframe " << slowest_ms << " ms, " << r.counts.nodes_without_images
              << " of 40 nodes without images\n";
  }
  {
    LoopCloser stopped(o, rig());  // destroyed with work queued and no finish(): joins promptly
    for (int i = 0; i < 5; ++i) stopped.addKeyframe(secondsToNs(i), downLooking(0.2 * i, 0, 0), left, right);
  }
}

namespace {

// Shells and stones (ellipses of random grey, 1-5 cm) on a blurred ground: corners a vocabulary
// can tell apart, as on a seabed; the noise floor above is alike everywhere at ORB's scale.
cv::Mat stonyFloor(unsigned seed) {
  cv::RNG rng(seed);
  cv::Mat img(kFloorPx, kFloorPx, CV_32F);
  rng.fill(img, cv::RNG::NORMAL, 0.5, 0.15);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 3.0);
  for (int i = 0; i < kFloorPx * kFloorPx / 4000; ++i) {
    const cv::Point c(rng.uniform(0, kFloorPx), rng.uniform(0, kFloorPx));
    const int r = rng.uniform(4, 25);
    const cv::Size axes(r, std::max(1, static_cast<int>(r * rng.uniform(0.3, 1.0))));
    cv::ellipse(img, c, axes, rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(rng.uniform(0.0, 1.0)), -1);
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.0);
  cv::Mat noise(kFloorPx, kFloorPx, CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 0.03);
  img += noise;
  cv::Mat out;
  img.convertTo(out, CV_8U, 255.0);
  return out;
}

cv::Mat leftView(const cv::Mat& floor, double x, double y, double yaw) {
  return render(floor, downLooking(x, y, yaw), camera(0));
}

// A small vocabulary trained on views of a floor that no test image shows (seed 99).
Vocabulary trainingFloorVocabulary() {
  const cv::Mat floor = stonyFloor(99);
  std::vector<cv::Mat> descriptors;
  for (int i = 0; i < 24; ++i)
    descriptors.push_back(orbDescriptors(leftView(floor, -1.6 + 0.13 * i, 0.8 * std::sin(i), 0.3 * i), 600));
  return Vocabulary::train(descriptors, VocabularyParams{10, 4, 12, 7});
}

}  // namespace

TEST(Vocabulary, SamePlaceScoresAboveOtherPlacesOfTheSameFloor) {
  const Vocabulary v = trainingFloorVocabulary();
  EXPECT_GT(v.words(), 1000);
  const cv::Mat floor = stonyFloor(11);
  BowDatabase db(v.words());
  // Nine places whose 1.6 x 1.2 m footprints do not overlap.
  for (int i = 0; i < 9; ++i)
    db.add(v.transform(orbDescriptors(leftView(floor, 1.6 * (i % 3 - 1), 1.2 * (i / 3 - 1), 0), 600)));
  // The centre place again, 4 cm and 10 degrees off: it must rank first, well above the rest.
  const BowVector q = v.transform(orbDescriptors(leftView(floor, 0.04, 0.03, 0.17), 600));
  const std::vector<double> s = db.scores(q);
  const size_t best = static_cast<size_t>(std::max_element(s.begin(), s.end()) - s.begin());
  EXPECT_EQ(best, 4u);
  double second = 0;
  for (size_t i = 0; i < s.size(); ++i)
    if (i != 4) second = std::max(second, s[i]);
  EXPECT_GT(s[4], 1.3 * second) << "same place " << s[4] << ", best other " << second;
  EXPECT_NEAR(s[4], bowScore(q, v.transform(orbDescriptors(leftView(floor, 0, 0, 0), 600))), 1e-6);
  EXPECT_NEAR(bowScore(q, q), 1.0, 1e-5);
}

TEST(Vocabulary, FileRoundTripsAndCorruptionIsRefusedNamingTheField) {
  const Vocabulary v = trainingFloorVocabulary();
  const std::string path = (std::filesystem::temp_directory_path() / "hvio_test_vocabulary.bow").string();
  v.save(path);
  const Vocabulary back = Vocabulary::load(path);
  const cv::Mat d = orbDescriptors(leftView(stonyFloor(11), 0, 0, 0), 600);
  EXPECT_EQ(back.transform(d), v.transform(d));
  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  auto refused = [&](const std::string& corrupt) -> std::string {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << corrupt;
    try {
      Vocabulary::load(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  std::string children = bytes;
  const std::int32_t far = 1 << 30;
  std::memcpy(children.data() + 28, &far, 4);  // the root's first child
  EXPECT_NE(refused(children).find("node 0 children"), std::string::npos) << refused(children);
  EXPECT_NE(refused(bytes.substr(0, bytes.size() - 3)).find("'size'"), std::string::npos);
  EXPECT_NE(refused("not a vocabulary at all").find("'magic'"), std::string::npos);
  std::remove(path.c_str());
  EXPECT_THROW(Vocabulary::load(path), InputError);
}

// A square circuit flown again; odometry drifts 0.5 m by the second lap, outside a 0.2-m search
// radius: the radius search has no candidate, the bag of words finds and closes the loop.
TEST(LoopCloser, BagOfWordsFindsARevisitBeyondTheOdometryRadius) {
  const cv::Mat floor = stonyFloor(11);
  auto vocabulary = std::make_shared<const Vocabulary>(trainingFloorVocabulary());
  auto fly = [&](PlaceRecognition how) {
    LoopOptions o;
    o.place_recognition = how;
    o.search_radius_m = 0.2;
    o.search_drift_fraction = 0;
    o.gate_translation_fraction = 0.1;
    o.min_node_interval_s = 0.5;
    o.odometry_sigma_fraction = 0.06;  // this synthetic odometry's drift: 0.5 m in 8 m
    o.queue_capacity = 64;             // every node keeps its images however far the loop thread lags
    LoopCloser closer(o, rig(), vocabulary);
    const gtsam::Pose3 T_b_c1(gtsam::Rot3(), gtsam::Point3(kBaselineM, 0, 0));
    for (int i = 0; i < 46; ++i) {  // 40 nodes a lap, 0.2 m apart on a 2 x 2 m square
      const int k = i % 40, side = k / 10;
      const double s = -1.0 + 0.2 * (k % 10);
      const double x = side == 0 ? s : side == 1 ? 1.0 : side == 2 ? -s : -1.0;
      const double y = side == 0 ? -1.0 : side == 1 ? s : side == 2 ? 1.0 : -s;
      const gtsam::Pose3 truth = downLooking(x, y, 0);
      const gtsam::Pose3 odom = downLooking(x, y + 0.5 * i / 40.0, 0);  // drift across the first lane
      closer.noteFrame(secondsToNs(i), odom);
      closer.addKeyframe(secondsToNs(i), odom, render(floor, truth, camera(0)),
                         render(floor, truth * T_b_c1, camera(kBaselineM)));
    }
    return closer.finish();
  };
  const LoopResult radius = fly(PlaceRecognition::Radius);
  const LoopResult bow = fly(PlaceRecognition::Bow);
  EXPECT_EQ(bow.counts.nodes_without_images, 0);
  EXPECT_EQ(radius.counts.candidates, 0);
  EXPECT_EQ(radius.counts.accepted, 0);
  EXPECT_GE(bow.counts.accepted, 2) << "queries " << bow.counts.queries << ", candidates " << bow.counts.candidates
                                    << ", verified " << bow.counts.verified;
  // The accepted loops measure the drift: the corrected last node is back near the truth.
  const gtsam::Pose3 last = bow.nodes.back().T_w_b_optimised;
  EXPECT_LT((last.translation() - downLooking(-1.0 + 0.2 * 5, -1.0, 0).translation()).norm(), 0.1);
}

TEST(LoopCloser, BagOfWordsWithoutAVocabularyIsAConfigError) {
  LoopOptions o;
  o.place_recognition = PlaceRecognition::Bow;
  EXPECT_THROW(LoopCloser(o, rig()), ConfigError);
  o.vocabulary = "/nonexistent/vocabulary.bow";
  EXPECT_THROW(loadVocabulary(o), InputError);
}

namespace {

// Loops offered to the consistency check: a false one (a look-alike place 0.8 m off) alone, then
// three true ones agreeing on the drift within 2 cm, then a false one inside a true streak.
std::vector<LoopConsistency::Decision> offerInjectedLoops(int consistent_detections) {
  LoopConsistency check(consistent_detections, 0.05);
  std::vector<LoopConsistency::Decision> all;
  auto take = [&](const std::vector<LoopConsistency::Decision>& d) { all.insert(all.end(), d.begin(), d.end()); };
  const Eigen::Vector3d drift(0.30, -0.10, 0.0), look_alike(0.8, 0.0, 0.0);
  take(check.offer(0, 10, 2, drift + look_alike));
  for (int n = 11; n <= 16; ++n) take(check.noLoopAt(n));
  take(check.offer(1, 17, 3, drift));
  take(check.offer(2, 18, 4, drift + Eigen::Vector3d(0.01, 0, 0)));
  take(check.offer(3, 19, 5, drift + Eigen::Vector3d(0, 0.02, 0)));
  for (int n = 20; n <= 30; ++n) take(check.noLoopAt(n));
  take(check.offer(4, 31, 8, drift));
  take(check.offer(5, 32, 9, drift - look_alike));
  take(check.offer(6, 33, 10, drift + Eigen::Vector3d(0.0, 0.01, 0)));
  take(check.offer(7, 34, 11, drift));
  take(check.finish());
  return all;
}

}  // namespace

// Step 5 (docs/loop_closure.md): false loops that passed the gates, injected among true ones, are
// refused; the true streaks are accepted. With the check off (one detection suffices) the same
// false loops are accepted: this is the test that fails when the check is removed.
TEST(LoopConsistency, FalseLoopsInjectedAmongTrueOnesAreRefused) {
  std::map<size_t, bool> with_check, without;
  for (const auto& d : offerInjectedLoops(2)) with_check[d.record] = d.accepted;
  for (const auto& d : offerInjectedLoops(1)) without[d.record] = d.accepted;
  ASSERT_EQ(with_check.size(), 8u);  // every loop decided exactly once
  EXPECT_FALSE(with_check[0]);
  EXPECT_FALSE(with_check[5]);
  for (size_t r : {1, 2, 3, 6, 7}) EXPECT_TRUE(with_check[r]) << "true loop " << r;
  EXPECT_FALSE(with_check[4]);  // its streak was broken by the false loop 5 before confirmation
  EXPECT_TRUE(without[0]);
  EXPECT_TRUE(without[5]);
}
