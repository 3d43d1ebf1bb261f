// The census's map (docs/census.md): back-projection by stereo points, landmarks or the seabed
// plane; one animal from a track over frames; two close animals seen together stay two; and
// method.md (M6): a second pass with odometry drift merges onto the first only when the animals
// move with their keyframes' loop corrections (with deform_on_loop off the double counts appear).
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <future>

#include "hvio/census/census_map.h"
#include "hvio/census/census_runner.h"
#include "hvio/core/errors.h"
#include "hvio/core/worker_queue.h"

using namespace hvio;
using namespace hvio::census;

namespace {

constexpr double kAltitudeM = 0.8;
constexpr double kFx = 460.0;

// A down-looking camera (x right, y down = world -y, z forward = world -z) on a level body.
frontend::CameraModel camera() {
  frontend::CameraCalibration c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = kFx;
  c.cx = 319.5;
  c.cy = 239.5;
  c.T_b_c = Eigen::Matrix4d::Identity();
  c.T_b_c(1, 1) = -1;
  c.T_b_c(2, 2) = -1;
  return frontend::CameraModel(c);
}

gtsam::Pose3 bodyAt(double x, double y) { return gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(x, y, kAltitudeM)); }

// The box a perfect detector draws around an animal of `size_m` on the floor at p_w.
CensusBox boxOf(const frontend::CameraModel& cam, const gtsam::Pose3& T_w_b, const Eigen::Vector3d& p_w, double size_m,
                int class_id = 0) {
  const gtsam::Pose3 T_w_c = T_w_b * gtsam::Pose3(cam.calibration().T_b_c);
  cv::Point2d uv;
  EXPECT_TRUE(cam.project(T_w_c.inverse().transformFrom(gtsam::Point3(p_w)), &uv));
  const float h = static_cast<float>(0.5 * size_m * kFx / kAltitudeM);
  return {class_id, 0.9f, {float(uv.x) - h, float(uv.y) - h, float(uv.x) + h, float(uv.y) + h}};
}

// A frame over a floor at z = 0: stereo points on a grid of the floor (exact), landmarks likewise.
CensusFrame frameAt(const frontend::CameraModel& cam, TimeNs t_ns, const gtsam::Pose3& T_w_b, bool stereo,
                    bool landmarks) {
  CensusFrame f;
  f.t_ns = t_ns;
  f.T_w_b = T_w_b;
  const gtsam::Pose3 T_c_w = (T_w_b * gtsam::Pose3(cam.calibration().T_b_c)).inverse();
  for (double dx = -0.6; dx <= 0.6; dx += 0.02) {
    for (double dy = -0.45; dy <= 0.45; dy += 0.02) {
      const Eigen::Vector3d p_w(T_w_b.x() + dx, T_w_b.y() + dy, 0.0);
      const Eigen::Vector3d p_c = T_c_w.transformFrom(gtsam::Point3(p_w));
      cv::Point2d uv;
      if (!cam.project(p_c, &uv)) continue;
      if (stereo) f.stereo.push_back({cv::Point2f(float(uv.x), float(uv.y)), p_c});
      if (landmarks && std::fmod(std::abs(dx) + 1e-9, 0.1) < 0.02) f.landmarks_w.push_back(p_w);
    }
  }
  return f;
}

CensusOptions censusOptions() {
  CensusOptions o;
  o.enabled = true;
  o.min_observations = 2;
  return o;
}

const std::vector<Eigen::Vector3d> kAnimals = {{1.0, 0.1, 0}, {1.6, -0.2, 0}, {2.2, 0.15, 0}, {2.8, -0.1, 0}};

// One pass along x over kAnimals whose odometry has drifted by `drift` (its poses and what it
// sees are all shifted), from t on; returns the time after it.
TimeNs flyPass(CensusMap& map, const frontend::CameraModel& cam, const Eigen::Vector3d& drift, TimeNs t) {
  for (double x = 0.6; x <= 3.2; x += 0.1, t += 250'000'000) {
    const gtsam::Pose3 truth = bodyAt(x, 0.0);
    const gtsam::Pose3 odom(gtsam::Rot3(), truth.translation() + drift);
    std::vector<CensusBox> boxes;
    for (const auto& a : kAnimals) {
      const CensusBox b = boxOf(cam, truth, a, 0.1);  // the image is of the true scene
      if (b.box_px[0] > 10 && b.box_px[2] < 630 && b.box_px[1] > 10 && b.box_px[3] < 470) boxes.push_back(b);
    }
    CensusFrame f = frameAt(cam, t, truth, true, true);
    f.T_w_b = odom;  // seen from where odometry thinks the camera is
    for (auto& l : f.landmarks_w) l += drift;
    map.addFrame(f, boxes);
  }
  return t;
}

// Two passes; the second pass's drift is undone by the loop correction of its keyframes.
std::vector<Animal> twoPasses(bool deform, const Eigen::Vector3d& drift, int* n_tracks = nullptr) {
  const frontend::CameraModel cam = camera();
  CensusOptions o = censusOptions();
  o.deform_on_loop = deform;
  CensusMap map(o, cam);
  Corrections corrections;
  TimeNs t = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::Vector3d d = pass == 0 ? Eigen::Vector3d::Zero() : drift;
    corrections.nodes.emplace_back(t, gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(-d)));
    t = flyPass(map, cam, d, t) + 20'000'000'000;  // a later pass: the tracks of the first have ended
  }
  const auto animals = map.finish(corrections);
  if (n_tracks) *n_tracks = map.counts().tracks;
  return animals;
}

}  // namespace

TEST(Census, BackProjectsByStereoThenLandmarksThenThePlane) {
  const frontend::CameraModel cam = camera();
  const CensusMap map(censusOptions(), cam);
  const gtsam::Pose3 T = bodyAt(2.0, 1.0);
  const Eigen::Vector3d p(2.1, 0.9, 0.0);
  const CensusBox box = boxOf(cam, T, p, 0.1);
  Observation ob;
  ASSERT_TRUE(map.backProject(frameAt(cam, 0, T, true, true), box, &ob));
  EXPECT_EQ(ob.method, DepthMethod::kStereo);
  EXPECT_LT((ob.p_w - p).norm(), 0.005);
  EXPECT_NEAR(ob.length_m, 0.1, 0.005);
  ASSERT_TRUE(map.backProject(frameAt(cam, 0, T, false, true), box, &ob));
  EXPECT_EQ(ob.method, DepthMethod::kLandmarks);
  EXPECT_LT((ob.p_w - p).norm(), 0.005);
  CensusFrame sparse = frameAt(cam, 0, T, false, true);
  sparse.landmarks_w.erase(std::remove_if(sparse.landmarks_w.begin(), sparse.landmarks_w.end(),
                                          [&](const Eigen::Vector3d& l) { return (l - p).norm() < 0.2; }),
                           sparse.landmarks_w.end());  // none inside the box: the floor's plane
  ASSERT_TRUE(map.backProject(sparse, box, &ob));
  EXPECT_EQ(ob.method, DepthMethod::kPlane);
  EXPECT_LT((ob.p_w - p).norm(), 0.005);
  EXPECT_FALSE(map.backProject(frameAt(cam, 0, T, false, false), box, &ob));  // no depth at all
}

TEST(Census, OneAnimalFromATrackOverFrames) {
  const frontend::CameraModel cam = camera();
  CensusMap map(censusOptions(), cam);
  const Eigen::Vector3d p(1.5, 0.0, 0.0);
  TimeNs t = 0;
  for (int i = 0; i <= 12; ++i, t += 100'000'000) {
    const double x = 1.2 + 0.05 * i;
    map.addFrame(frameAt(cam, t, bodyAt(x, 0.05), true, false), {boxOf(cam, bodyAt(x, 0.05), p, 0.12)});
  }
  const auto animals = map.finish({});
  ASSERT_EQ(animals.size(), 1u);
  EXPECT_EQ(map.counts().tracks, 1);
  EXPECT_EQ(animals[0].observations, 13);
  EXPECT_LT((animals[0].p_w - p).norm(), 0.005);
  EXPECT_EQ(animals[0].depth_method, DepthMethod::kStereo);
}

TEST(Census, TwoCloseAnimalsSeenTogetherStayTwo) {
  const frontend::CameraModel cam = camera();
  CensusMap map(censusOptions(), cam);
  const Eigen::Vector3d a(1.5, 0.0, 0.0), b(1.5, 0.09, 0.0);  // 9 cm apart, 6-cm animals
  TimeNs t = 0;
  for (double x = 1.3; x <= 1.7; x += 0.05, t += 100'000'000) {
    const gtsam::Pose3 T = bodyAt(x, 0.0);
    map.addFrame(frameAt(cam, t, T, true, false), {boxOf(cam, T, a, 0.06), boxOf(cam, T, b, 0.06)});
  }
  EXPECT_EQ(map.finish({}).size(), 2u);
}

// method.md (M6): fails when the deformation is removed (CensusMap::deform returning p unchanged).
TEST(Census, LoopCorrectionMergesTheSecondPassM6) {
  const Eigen::Vector3d drift(0.3, -0.12, 0.0);
  int tracks = 0;
  const auto with_m6 = twoPasses(true, drift, &tracks);
  EXPECT_EQ(tracks, 8);  // each pass tracks each animal once
  EXPECT_EQ(with_m6.size(), 4u);
  for (const auto& a : with_m6) EXPECT_GT(a.observations, 6);
  const auto without = twoPasses(false, drift);
  EXPECT_EQ(without.size(), 8u) << "without M6 the revisit counts every animal twice";
}

TEST(Census, DeformMovesAPointWithItsKeyframes) {
  Corrections c;
  c.nodes = {{0, gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(0.1, 0, 0))},
             {10, gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(0.3, 0, 0))}};
  const Eigen::Vector3d p(0.5, 0, 0);
  EXPECT_NEAR(CensusMap::deform(p, {{0, 1.0}, {10, 1.0}}, c).x(), 0.7, 1e-9);  // the mean of the two
  EXPECT_NEAR(CensusMap::deform(p, {{10, 1.0}}, c).x(), 0.8, 1e-9);
  EXPECT_NEAR(CensusMap::deform(p, {{0, 3.0}, {12, 1.0}}, c).x(), 0.65,
              1e-9);  // weighted; after the last node: its correction
}

// The live census (issue 21): a loop correction accepted during the run moves the animals the map
// holds (M6) and merges them again at once, before the end; without M6 the revisit stays doubled.
TEST(Census, OnlineReMergeAfterALoopCorrection) {
  const Eigen::Vector3d drift(0.3, -0.12, 0.0);
  for (const bool deform : {true, false}) {
    const frontend::CameraModel cam = camera();
    CensusOptions o = censusOptions();
    o.deform_on_loop = deform;
    CensusMap map(o, cam);
    TimeNs t = flyPass(map, cam, Eigen::Vector3d::Zero(), 0) + 20'000'000'000;
    const TimeNs t_second = t;
    t = flyPass(map, cam, drift, t) + 20'000'000'000;
    map.addFrame(frameAt(cam, t, bodyAt(10, 10), true, false), {});  // nothing in view: the tracks end
    EXPECT_EQ(map.animals().size(), 8u) << "before the loop the drifted pass is apart";
    Corrections c;
    c.nodes = {{0, gtsam::Pose3()}, {t_second, gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(-drift))}};
    map.setCorrections(c);
    const auto live = map.animals();
    EXPECT_EQ(live.size(), deform ? 4u : 8u) << (deform ? "M6 on" : "M6 off");
    if (deform)
      for (const auto& a : live) EXPECT_GT(a.observations, 6);
    EXPECT_EQ(map.counts().placements, 1);
  }
}

// Memory stays flat (issue 21): 40 passes over four animals, then hovering over one for 400
// census frames: the map holds four animals, each with at most max_cluster_members tracks of at
// most max_track_samples anchors; the hovering track's samples stay capped.
TEST(Census, StorageStaysBoundedOverALongRun) {
  const frontend::CameraModel cam = camera();
  CensusOptions o = censusOptions();
  CensusMap map(o, cam);
  TimeNs t = 0;
  size_t most_clusters = 0;
  for (int pass = 0; pass < 40; ++pass) {
    t = flyPass(map, cam, Eigen::Vector3d::Zero(), t) + 3'000'000'000;
    most_clusters = std::max(most_clusters, map.storage().clusters);
  }
  EXPECT_LE(most_clusters, 8u) << "ended passes are merged as the run goes, not at its end";
  for (int i = 0; i < 400; ++i, t += 300'000'000) {
    const gtsam::Pose3 T = bodyAt(1.6 + 0.02 * std::sin(0.1 * i), -0.2);
    map.addFrame(frameAt(cam, t, T, true, false), {boxOf(cam, T, kAnimals[1], 0.1)});
  }
  const CensusStorage live = map.storage();
  EXPECT_EQ(live.active_tracks, 1u);
  EXPECT_LE(live.samples, 2u * static_cast<size_t>(o.max_track_samples));
  const auto animals = map.finish({});
  const CensusStorage end = map.storage();
  EXPECT_EQ(animals.size(), 4u);
  EXPECT_EQ(end.clusters, 4u);
  EXPECT_LE(end.members, 4u * static_cast<size_t>(o.max_cluster_members));
  EXPECT_LE(end.anchors, end.members * static_cast<size_t>(o.max_track_samples));
  int observations = 0;
  for (const auto& a : animals) {
    observations += a.observations;
    double nearest_m = 1e9;
    for (const auto& p : kAnimals) nearest_m = std::min(nearest_m, (a.p_w - p).norm());
    EXPECT_LT(nearest_m, 0.01) << a.id;
  }
  EXPECT_EQ(observations, map.counts().boxes_used) << "every observation is counted once";
}

// The census's and the loop closer's queue: never blocks the producer, refuses (and counts) a
// counted item beyond the capacity, always takes an uncounted one, works off everything on close.
TEST(WorkerQueue, NeverBlocksCountsRefusalsAndDrainsOnClose) {
  std::promise<void> release;
  const std::shared_future<void> gate = release.get_future().share();
  std::atomic<bool> started{false};
  std::atomic<int> done{0};
  WorkerQueue<int> q(2, [&](int& v) {
    if (v == 0) {
      started = true;
      gate.wait();  // the worker is busy with the first item
    }
    ++done;
  });
  ASSERT_TRUE(q.push(0));
  while (!started) std::this_thread::yield();
  EXPECT_TRUE(q.push(1));
  EXPECT_TRUE(q.push(2));
  EXPECT_FALSE(q.hasRoom());
  EXPECT_FALSE(q.push(3)) << "a third counted item would wait beyond the capacity";
  q.pushUncounted(4);
  EXPECT_EQ(q.refused(), 1);
  EXPECT_EQ(q.maxQueued(), 3u);
  release.set_value();
  q.close();
  EXPECT_EQ(done, 4);
  EXPECT_FALSE(q.push(5)) << "closed";
}

TEST(Census, OracleBoxesNameTheBrokenField) {
  const std::string path = ::testing::TempDir() + "/census_bad_coco.json";
  { std::ofstream(path) << R"({"images": [{"id": 0, "file_name": "1.png"}], "annotations": [], "categories": []})"; }
  try {
    OracleBoxes boxes(path, 0.0);
    FAIL() << "a COCO image without timestamp_ns was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("timestamp_ns"), std::string::npos) << e.what();
  }
}

// The detector learnt the species in colour and the pipeline decodes grey: a keyframe's colour
// decoder is used when it gives the frame in colour, and the grey frame serves when it fails.
TEST(Census, DetectorSeesKeyframesInColourWhenTheSourceHasIt) {
  CensusOptions o;
  o.enabled = true;
  o.model = std::string(HVIO_SOURCE_DIR) + "/../models/detector/uodd_detector.onnx";
  const frontend::CameraModel cam = camera();
  CensusRunner runner(o, cam, nullptr, inference::OnnxRuntimeOptions{});
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(90));
  int decoded = 0;
  const ColourDecoder colour = [&] {
    ++decoded;
    return cv::Mat(480, 640, CV_8UC3, cv::Scalar(40, 120, 90));
  };
  const ColourDecoder broken = []() -> cv::Mat { throw InputError("frame.png: image cannot be decoded in colour"); };
  ASSERT_TRUE(runner.addKeyframe(1000, bodyAt(0, 0), grey, {}, {}, colour));
  ASSERT_TRUE(runner.addKeyframe(2000, bodyAt(0.1, 0), grey, {}, {}, broken));
  ASSERT_TRUE(runner.addKeyframe(3000, bodyAt(0.2, 0), grey, {}, {}));
  const CensusResult r = runner.finish({});
  EXPECT_EQ(decoded, 1);
  EXPECT_EQ(r.colour_frames, 1);
  EXPECT_EQ(r.keyframes_offered, 3);
}
