// Pinhole camera with radial-tangential (OpenCV k1 k2 p1 p2) or equidistant (Kannala-Brandt,
// cv::fisheye k1..k4) distortion: pixel <-> normalised image plane <-> bearing.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace hvio::frontend {

enum class DistortionModel { kNone, kRadtan, kEquidistant };

/// "none" | "radtan" | "equidistant"; throws InputError naming `where` for anything else.
DistortionModel distortionModelFromString(const std::string& name, const std::string& where);
std::string toString(DistortionModel model);

/// Calibration of one camera (what a sensor.yaml / Kalibr camchain holds).
struct CameraCalibration {
  std::string name = "cam0";
  int width = 0, height = 0;              ///< px
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< px
  DistortionModel distortion_model = DistortionModel::kNone;
  std::array<double, 4> distortion{0, 0, 0, 0};         ///< radtan: k1 k2 p1 p2; equidistant: k1..k4
  Eigen::Matrix4d T_b_c = Eigen::Matrix4d::Identity();  ///< camera pose in the body (IMU) frame

  /// Throws InputError naming the camera and the field for a non-positive size or focal
  /// length, or a T_b_c that is not rigid.
  void validate() const;
};

/// A stereo rig: left (cam0) and right (cam1) calibration.
struct StereoCalibration {
  CameraCalibration left, right;
  /// Right camera in the left camera's frame: p_c0 = T_c0_c1 * p_c1.
  Eigen::Isometry3d T_c0_c1() const;
};

/// The projection functions of one calibration. Pure, cheap, copyable.
class CameraModel {
 public:
  explicit CameraModel(CameraCalibration calib);
  const CameraCalibration& calibration() const { return calib_; }

  /// Normalised undistorted (x, y) = (X/Z, Y/Z) -> distorted pixel.
  cv::Point2d distortNormalised(const cv::Point2d& xy) const;
  /// Distorted pixel -> normalised undistorted (x, y); false if the iteration did not converge.
  bool undistortToNormalised(const cv::Point2d& uv, cv::Point2d* xy) const;

  /// Point in the camera frame -> pixel; false behind the camera (Z <= 0).
  bool project(const Eigen::Vector3d& p_c, cv::Point2d* uv) const;
  /// Pixel -> unit bearing in the camera frame; false where undistortion fails.
  bool unproject(const cv::Point2d& uv, Eigen::Vector3d* bearing_c) const;

  /// Batch undistortion to normalised coordinates (NaN where it fails).
  std::vector<cv::Point2d> undistortPoints(const std::vector<cv::Point2f>& uv) const;

  bool inImage(const cv::Point2f& uv, float border_px = 0.f) const {
    return uv.x >= border_px && uv.y >= border_px && uv.x <= calib_.width - 1 - border_px &&
           uv.y <= calib_.height - 1 - border_px;
  }

 private:
  CameraCalibration calib_;
};

}  // namespace hvio::frontend
