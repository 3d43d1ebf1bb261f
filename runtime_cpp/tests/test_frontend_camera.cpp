// Camera models against OpenCV's own (cv::projectPoints, cv::fisheye), and round trips.
#include <gtest/gtest.h>

#include <random>

#include <opencv2/calib3d.hpp>

#include "hvio/core/errors.h"
#include "hvio/frontend/camera_model.h"

using namespace hvio::frontend;

namespace {

CameraCalibration makeCalib(DistortionModel model) {
  CameraCalibration c;
  c.name = "test";
  c.width = 752;
  c.height = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.distortion_model = model;
  if (model == DistortionModel::kRadtan) c.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  if (model == DistortionModel::kEquidistant) c.distortion = {-0.0138, 0.0214, -0.0121, 0.0024};
  return c;
}

std::vector<cv::Point3d> randomPoints(int n, double max_angle_tan, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-max_angle_tan, max_angle_tan), z(0.5, 20.0);
  std::vector<cv::Point3d> p;
  for (int i = 0; i < n; ++i) {
    const double d = z(rng);
    p.emplace_back(u(rng) * d, u(rng) * 0.7 * d, d);
  }
  return p;
}

cv::Mat K(const CameraCalibration& c) { return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1); }

}  // namespace

TEST(FrontendCamera, RadtanProjectionMatchesOpenCV) {
  const auto c = makeCalib(DistortionModel::kRadtan);
  const CameraModel cam(c);
  const auto pts = randomPoints(500, 0.75, 1);
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K(c),
                    std::vector<double>(c.distortion.begin(), c.distortion.end()), ref);
  for (size_t i = 0; i < pts.size(); ++i) {
    cv::Point2d uv;
    ASSERT_TRUE(cam.project({pts[i].x, pts[i].y, pts[i].z}, &uv));
    EXPECT_NEAR(uv.x, ref[i].x, 1e-6);
    EXPECT_NEAR(uv.y, ref[i].y, 1e-6);
  }
}

TEST(FrontendCamera, EquidistantProjectionMatchesCvFisheye) {
  const auto c = makeCalib(DistortionModel::kEquidistant);
  const CameraModel cam(c);
  const auto pts = randomPoints(500, 1.5, 2);  // up to ~56 degrees off axis
  std::vector<cv::Point2d> ref;
  cv::fisheye::projectPoints(pts, ref, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K(c),
                             std::vector<double>(c.distortion.begin(), c.distortion.end()));
  for (size_t i = 0; i < pts.size(); ++i) {
    cv::Point2d uv;
    ASSERT_TRUE(cam.project({pts[i].x, pts[i].y, pts[i].z}, &uv));
    EXPECT_NEAR(uv.x, ref[i].x, 1e-6);
    EXPECT_NEAR(uv.y, ref[i].y, 1e-6);
  }
}

TEST(FrontendCamera, UndistortMatchesOpenCVAndRoundTrips) {
  for (auto model : {DistortionModel::kNone, DistortionModel::kRadtan, DistortionModel::kEquidistant}) {
    const auto c = makeCalib(model);
    const CameraModel cam(c);
    // Every 20th pixel of the image: pixel -> bearing -> pixel.
    std::vector<cv::Point2d> px;
    for (int y = 0; y < c.height; y += 20)
      for (int x = 0; x < c.width; x += 20) px.emplace_back(x, y);
    std::vector<cv::Point2d> ref;
    const std::vector<double> D(c.distortion.begin(), c.distortion.end());
    if (model == DistortionModel::kEquidistant) {
      cv::fisheye::undistortPoints(px, ref, K(c), D, cv::noArray(), cv::noArray(),
                                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
    } else {
      cv::undistortPoints(px, ref, K(c), model == DistortionModel::kRadtan ? cv::Mat(D) : cv::Mat(), cv::noArray(),
                          cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-14));
    }
    for (size_t i = 0; i < px.size(); ++i) {
      cv::Point2d xy;
      ASSERT_TRUE(cam.undistortToNormalised(px[i], &xy)) << toString(model) << " at " << px[i];
      // OpenCV's iteration stops earlier than ours: compare in pixels, 1e-3 px.
      EXPECT_NEAR(xy.x * c.fx, ref[i].x * c.fx, 1e-3) << toString(model) << " at " << px[i];
      EXPECT_NEAR(xy.y * c.fy, ref[i].y * c.fy, 1e-3) << toString(model) << " at " << px[i];
      Eigen::Vector3d b;
      ASSERT_TRUE(cam.unproject(px[i], &b));
      EXPECT_NEAR(b.norm(), 1.0, 1e-12);
      cv::Point2d back;
      ASSERT_TRUE(cam.project(b * 3.7, &back));
      EXPECT_NEAR(back.x, px[i].x, 1e-6) << toString(model);
      EXPECT_NEAR(back.y, px[i].y, 1e-6) << toString(model);
    }
  }
}

TEST(FrontendCamera, BehindTheCameraAndBadCalibration) {
  const CameraModel cam(makeCalib(DistortionModel::kRadtan));
  cv::Point2d uv;
  EXPECT_FALSE(cam.project({0.1, 0.2, -1.0}, &uv));
  EXPECT_FALSE(cam.project({0.1, 0.2, 0.0}, &uv));
  auto bad = makeCalib(DistortionModel::kRadtan);
  bad.fx = -1;
  EXPECT_THROW(CameraModel{bad}, hvio::InputError);
  bad = makeCalib(DistortionModel::kRadtan);
  bad.T_b_c(0, 0) = 2.0;  // not a rotation
  EXPECT_THROW(CameraModel{bad}, hvio::InputError);
  EXPECT_THROW(distortionModelFromString("pinhole-radtan", "cam0"), hvio::InputError);
}
