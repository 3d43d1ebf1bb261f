#include "hvio/loop/loop_verifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>

#include "hvio/core/format.h"

namespace hvio::loop {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr int kRansacIterations = 300;

gtsam::Pose3 poseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  cv::cv2eigen(R_cv, R);
  return gtsam::Pose3(gtsam::Rot3(R), gtsam::Point3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

}  // namespace

LoopCheck verifyGeometry(const KeyframeFeatures& query, const KeyframeFeatures& match,
                         const std::vector<std::pair<int, int>>& pairs, const gtsam::Pose3& T_b_c0, double fx_px,
                         const LoopOptions& o) {
  LoopCheck c;
  c.matches = static_cast<int>(pairs.size());
  if (c.matches < o.min_inliers) {
    c.reason = "matches";
    c.detail = std::to_string(c.matches) + " matches < " + std::to_string(o.min_inliers);
    return c;
  }
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& [i, j] : pairs) {
    object.emplace_back(match.p_b[j].x(), match.p_b[j].y(), match.p_b[j].z());
    image.push_back(query.xn[i]);
  }
  // Normalised coordinates: K = I, the threshold in pixels over the focal length.
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const bool solved = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, kRansacIterations,
                                         o.ransac_px / fx_px, 0.999, inliers, cv::SOLVEPNP_EPNP);
  c.inliers = static_cast<int>(inliers.size());
  if (!solved || c.inliers < o.min_inliers) {
    c.reason = "inliers";
    c.detail = std::to_string(c.inliers) + " PnP inliers of " + std::to_string(c.matches) + " < " +
               std::to_string(o.min_inliers);
    return c;
  }
  // Refine on the inliers (Levenberg-Marquardt on the reprojection error).
  std::vector<cv::Point3d> obj_in;
  std::vector<cv::Point2d> img_in;
  for (int k : inliers) {
    obj_in.push_back(object[k]);
    img_in.push_back(image[k]);
  }
  cv::solvePnP(obj_in, img_in, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
  const gtsam::Pose3 T_c0q_bm = poseFromRvecTvec(rvec, tvec);  // p_c0q = T * p_bm
  c.T_query_match = T_b_c0 * T_c0q_bm;
  c.ok = true;
  return c;
}

LoopDisagreement disagreement(const gtsam::Pose3& T_w_q, const gtsam::Pose3& T_w_m, const gtsam::Pose3& T_q_m) {
  // Where the loop puts the match, seen from the query's odometry pose, against odometry's match.
  const gtsam::Pose3 T_w_m_loop = T_w_q * T_q_m;
  LoopDisagreement d;
  const gtsam::Vector3 ez(0, 0, 1);
  const gtsam::Vector3 g_odom = T_w_m.rotation().transpose() * ez;
  const gtsam::Vector3 g_loop = T_w_m_loop.rotation().transpose() * ez;
  d.tilt_deg = std::acos(std::clamp(g_odom.dot(g_loop), -1.0, 1.0)) * kRadToDeg;
  const gtsam::Matrix3 C = (T_w_m_loop.rotation() * T_w_m.rotation().inverse()).matrix();
  d.yaw_deg = std::abs(std::atan2(C(1, 0), C(0, 0))) * kRadToDeg;
  d.translation_m = (T_w_m_loop.translation() - T_w_m.translation()).norm();
  return d;
}

void gateAgainstOdometry(const gtsam::Pose3& T_w_q, const gtsam::Pose3& T_w_m, double path_m, const LoopOptions& o,
                         LoopCheck* c) {
  if (!c->ok) return;
  const LoopDisagreement d = disagreement(T_w_q, T_w_m, c->T_query_match);
  const double yaw_gate = o.gate_yaw_deg + o.gate_yaw_deg_per_m * path_m;
  const double t_gate = o.gate_translation_m + o.gate_translation_fraction * path_m;
  if (d.tilt_deg > o.gate_tilt_deg) {
    c->reason = "tilt";
    c->detail = "roll/pitch " + fixed(d.tilt_deg, 2) + " deg off gravity > " + fixed(o.gate_tilt_deg, 2);
  } else if (d.yaw_deg > yaw_gate) {
    c->reason = "yaw";
    c->detail = "yaw " + fixed(d.yaw_deg, 2) + " deg off odometry > " + fixed(yaw_gate, 2);
  } else if (d.translation_m > t_gate) {
    c->reason = "translation";
    c->detail = "translation " + fixed(d.translation_m, 3) + " m off odometry > " + fixed(t_gate, 3);
  } else {
    return;
  }
  c->ok = false;
}

}  // namespace hvio::loop
