#include "hvio/loop/keyframe_features.h"

#include <opencv2/features2d.hpp>

#include <cmath>

namespace hvio::loop {

namespace {

constexpr float kRatio = 0.8f;       // Lowe's ratio test
constexpr float kMaxHamming = 64.f;  // of 256 bits: ORB-SLAM's TH_HIGH is 100, its TH_LOW 50

struct OrbImage {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  std::vector<cv::Point2d> xn;
  std::vector<bool> ok;
};

cv::Ptr<cv::ORB> makeOrb(int n_features) {
  return cv::ORB::create(n_features, 1.2f, 6, 19, 0, 2, cv::ORB::HARRIS_SCORE, 31, 12);
}

OrbImage detectOrb(const cv::Mat& image, const frontend::CameraModel& model, int n_features) {
  OrbImage out;
  cv::Ptr<cv::ORB> orb = makeOrb(n_features);
  orb->detectAndCompute(image, cv::noArray(), out.keypoints, out.descriptors);
  out.xn.resize(out.keypoints.size());
  out.ok.resize(out.keypoints.size());
  for (size_t i = 0; i < out.keypoints.size(); ++i) {
    cv::Point2d xy;
    out.ok[i] = model.undistortToNormalised(out.keypoints[i].pt, &xy);
    out.xn[i] = xy;
  }
  return out;
}

// Midpoint of the two rays (left camera frame); false if they do not meet well.
bool triangulate(const cv::Point2d& xl, const cv::Point2d& xr, const Eigen::Matrix4d& T_l_r, double fx,
                 const LoopOptions& o, Eigen::Vector3d* p_l) {
  const Eigen::Vector3d a(xl.x, xl.y, 1.0);
  const Eigen::Matrix3d R = T_l_r.topLeftCorner<3, 3>();
  const Eigen::Vector3d c = T_l_r.topRightCorner<3, 1>();
  const Eigen::Vector3d b = R * Eigen::Vector3d(xr.x, xr.y, 1.0);
  // min |s a - (c + u b)|^2 over s, u
  Eigen::Matrix2d A;
  A << a.dot(a), -a.dot(b), a.dot(b), -b.dot(b);
  const Eigen::Vector2d rhs(a.dot(c), b.dot(c));
  if (std::abs(A.determinant()) < 1e-12) return false;
  const Eigen::Vector2d su = A.inverse() * rhs;
  if (su(0) <= 0.05 || su(1) <= 0.05) return false;
  const Eigen::Vector3d p = 0.5 * (su(0) * a + c + su(1) * b);
  if (p.z() <= 0.05 || p.norm() > o.max_depth_m) return false;
  const Eigen::Vector3d p_r = R.transpose() * (p - c);
  if (p_r.z() <= 0.05) return false;
  const double el = std::hypot(p.x() / p.z() - xl.x, p.y() / p.z() - xl.y);
  const double er = std::hypot(p_r.x() / p_r.z() - xr.x, p_r.y() / p_r.z() - xr.y);
  if (std::max(el, er) * fx > o.stereo_max_residual_px) return false;
  *p_l = p;
  return true;
}

}  // namespace

KeyframeFeatures extractKeyframeFeatures(TimeNs t_ns, const cv::Mat& left, const cv::Mat& right, const StereoRig& rig,
                                         const LoopOptions& o) {
  KeyframeFeatures kf;
  kf.t_ns = t_ns;
  const OrbImage l = detectOrb(left, rig.left, o.orb_features);
  std::vector<int> keep;
  for (size_t i = 0; i < l.keypoints.size(); ++i) {
    if (l.ok[i]) keep.push_back(static_cast<int>(i));
  }
  kf.descriptors = cv::Mat(static_cast<int>(keep.size()), 32, CV_8U);
  for (size_t k = 0; k < keep.size(); ++k) {
    l.descriptors.row(keep[k]).copyTo(kf.descriptors.row(static_cast<int>(k)));
    kf.xn.push_back(l.xn[keep[k]]);
  }
  kf.p_b.assign(keep.size(), Eigen::Vector3d::Zero());
  kf.has_point.assign(keep.size(), 0);
  if (right.empty() || keep.empty()) return kf;
  const OrbImage r = detectOrb(right, rig.right, o.orb_features);
  if (r.keypoints.empty()) return kf;
  const Eigen::Matrix4d T_b_l = rig.left.calibration().T_b_c, T_b_r = rig.right.calibration().T_b_c;
  const Eigen::Matrix4d T_l_r = T_b_l.inverse() * T_b_r;
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(kf.descriptors, r.descriptors, knn, 2);
  for (const auto& m : knn) {
    if (m.empty() || m[0].distance > kMaxHamming) continue;
    if (m.size() > 1 && m[0].distance > kRatio * m[1].distance) continue;
    const int i = m[0].queryIdx, j = m[0].trainIdx;
    if (!r.ok[j]) continue;
    Eigen::Vector3d p_l;
    if (!triangulate(kf.xn[i], r.xn[j], T_l_r, rig.left.calibration().fx, o, &p_l)) continue;
    kf.p_b[i] = T_b_l.topLeftCorner<3, 3>() * p_l + T_b_l.topRightCorner<3, 1>();
    kf.has_point[i] = 1;
    ++kf.n_points;
  }
  return kf;
}

cv::Mat orbDescriptors(const cv::Mat& grey, int n_features) {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  makeOrb(n_features)->detectAndCompute(grey, cv::noArray(), keypoints, descriptors);
  return descriptors;
}

std::vector<std::pair<int, int>> matchToPoints(const KeyframeFeatures& query, const KeyframeFeatures& match) {
  std::vector<std::pair<int, int>> out;
  if (query.descriptors.empty() || match.n_points < 2) return out;
  cv::Mat train(match.n_points, 32, CV_8U);
  std::vector<int> index;
  for (int j = 0; j < match.descriptors.rows; ++j) {
    if (!match.has_point[j]) continue;
    match.descriptors.row(j).copyTo(train.row(static_cast<int>(index.size())));
    index.push_back(j);
  }
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query.descriptors, train, knn, 2);
  for (const auto& m : knn) {
    if (m.empty() || m[0].distance > kMaxHamming) continue;
    if (m.size() > 1 && m[0].distance > kRatio * m[1].distance) continue;
    out.emplace_back(m[0].queryIdx, index[m[0].trainIdx]);
  }
  return out;
}

}  // namespace hvio::loop
