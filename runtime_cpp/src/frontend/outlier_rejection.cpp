#include "hvio/frontend/outlier_rejection.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

namespace hvio::frontend {
namespace {

// Sampson distance of x1^T E x0 = 0, in normalised units.
double sampson(const Eigen::Matrix3d& E, const Eigen::Vector3d& x0, const Eigen::Vector3d& x1) {
  const Eigen::Vector3d Ex0 = E * x0, Etx1 = E.transpose() * x1;
  const double num = x1.dot(Ex0);
  const double den = Ex0.x() * Ex0.x() + Ex0.y() * Ex0.y() + Etx1.x() * Etx1.x() + Etx1.y() * Etx1.y();
  return den > 1e-30 ? std::abs(num) / std::sqrt(den) : 0.0;
}

// Known rotation: x1 ~ R x0 + t, so t . ((R b0) x b1) = 0 for every correspondence. Two of
// them fix the direction t = n_a x n_b; the residual is the angle of b1 from the epipolar plane.
OutlierRejection translationRansac(const std::vector<Eigen::Vector3d>& rb0, const std::vector<Eigen::Vector3d>& b1,
                                   double thr_rad, const RansacOptions& o) {
  const size_t n = rb0.size();
  std::vector<Eigen::Vector3d> nrm(n);
  for (size_t i = 0; i < n; ++i) nrm[i] = rb0[i].cross(b1[i]);
  auto residual = [&](const Eigen::Vector3d& t, size_t i) {
    const double plane = t.cross(rb0[i]).norm();
    // Point along t (or parallax-free): only the residual flow |n_i| can be judged.
    if (plane < 1e-9) return nrm[i].norm();
    return std::abs(t.dot(nrm[i])) / plane;
  };
  OutlierRejection out;
  out.model = "translation_given_rotation";
  out.ran = true;
  std::mt19937 rng(12345);  // fixed seed: the same frames give the same answer
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  size_t best_count = 0;
  Eigen::Vector3d best_t = Eigen::Vector3d::UnitZ();
  // Parallax-free set: every point is consistent with any translation (pure rotation).
  size_t still = 0;
  for (size_t i = 0; i < n; ++i) still += nrm[i].norm() < thr_rad;
  if (still == n) {
    out.inlier.assign(n, 1);
    out.residual_px.assign(n, 0.f);
    for (size_t i = 0; i < n; ++i) out.residual_px[i] = static_cast<float>(nrm[i].norm());
    return out;
  }
  int iterations = o.max_iterations;
  for (int it = 0; it < iterations; ++it) {
    const size_t a = pick(rng), b = pick(rng);
    if (a == b) continue;
    Eigen::Vector3d t = nrm[a].cross(nrm[b]);
    if (t.norm() < 1e-12) continue;
    t.normalize();
    size_t count = 0;
    for (size_t i = 0; i < n; ++i) count += residual(t, i) < thr_rad;
    if (count > best_count) {
      best_count = count;
      best_t = t;
      const double w = static_cast<double>(count) / static_cast<double>(n);
      const double denom = std::log(std::max(1e-12, 1.0 - w * w));
      if (denom < 0) {
        iterations = std::min(o.max_iterations, static_cast<int>(std::ceil(std::log(1.0 - o.confidence) / denom)));
      }
    }
  }
  out.inlier.resize(n);
  out.residual_px.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double r = residual(best_t, i);
    out.inlier[i] = r < thr_rad;
    out.residual_px[i] = static_cast<float>(r);  // scaled to px by the caller
  }
  return out;
}

}  // namespace

OutlierRejection rejectOutliers(const std::vector<cv::Point2d>& x_prev, const std::vector<cv::Point2d>& x_cur,
                                double focal_px, const RansacOptions& o, const Eigen::Matrix3d* R_cur_prev) {
  const size_t n = x_prev.size();
  OutlierRejection out;
  out.model = "none";
  out.inlier.assign(n, 1);
  out.residual_px.assign(n, 0.f);
  if (!o.enabled || static_cast<int>(n) < o.min_points) return out;
  const double thr = o.threshold_px / focal_px;

  std::vector<Eigen::Vector3d> b0(n), b1(n);
  std::vector<double> flow(n);
  for (size_t i = 0; i < n; ++i) {
    b0[i] = Eigen::Vector3d(x_prev[i].x, x_prev[i].y, 1.0).normalized();
    b1[i] = Eigen::Vector3d(x_cur[i].x, x_cur[i].y, 1.0).normalized();
    flow[i] = b0[i].cross(b1[i]).norm();
  }
  std::vector<double> sorted = flow;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double median_flow = sorted[n / 2];

  if (R_cur_prev != nullptr || median_flow < 3.0 * thr) {
    // With a rotation prior, or with so little image motion that an essential matrix is not
    // determined: the camera is taken as still (R = I) unless the IMU says otherwise.
    const Eigen::Matrix3d R = R_cur_prev ? *R_cur_prev : Eigen::Matrix3d::Identity();
    std::vector<Eigen::Vector3d> rb0(n);
    for (size_t i = 0; i < n; ++i) rb0[i] = R * b0[i];
    out = translationRansac(rb0, b1, thr, o);
    for (auto& r : out.residual_px) r = static_cast<float>(r * focal_px);
    return out;
  }

  std::vector<cv::Point2d> p0(x_prev), p1(x_cur);
  cv::Mat mask;
  const cv::Mat E_all =
      cv::findEssentialMat(p0, p1, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, o.confidence, thr, o.max_iterations, mask);
  if (E_all.rows < 3) return out;  // no model: keep every track rather than lose them all
  Eigen::Matrix3d E;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) E(r, c) = E_all.at<double>(r, c);
  out.ran = true;
  out.model = "essential";
  for (size_t i = 0; i < n; ++i) {
    const double d =
        sampson(E, Eigen::Vector3d(x_prev[i].x, x_prev[i].y, 1.0), Eigen::Vector3d(x_cur[i].x, x_cur[i].y, 1.0));
    out.residual_px[i] = static_cast<float>(d * focal_px);
    out.inlier[i] = mask.at<unsigned char>(static_cast<int>(i)) != 0;
  }
  return out;
}

}  // namespace hvio::frontend
