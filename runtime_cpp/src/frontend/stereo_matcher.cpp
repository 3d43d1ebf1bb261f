#include "hvio/frontend/stereo_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace hvio::frontend {

void epipolarCheck(const CameraModel& left, const CameraModel& right, const Eigen::Isometry3d& T_c1_c0,
                   const cv::Point2f& uv0, const cv::Point2f& uv1, float* epipolar_px, float* depth_m) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  *epipolar_px = nan;
  *depth_m = nan;
  cv::Point2d n0, n1;
  if (!left.undistortToNormalised(uv0, &n0) || !right.undistortToNormalised(uv1, &n1)) return;
  const Eigen::Vector3d x0(n0.x, n0.y, 1.0), x1(n1.x, n1.y, 1.0);
  const Eigen::Matrix3d R = T_c1_c0.rotation();
  const Eigen::Vector3d t = T_c1_c0.translation();
  // Epipolar line of x0 in the right normalised plane: l = [t]x R x0 (essential matrix).
  const Eigen::Vector3d l = t.cross(R * x0);
  const double ln = std::hypot(l.x(), l.y());
  if (ln < 1e-12) return;
  *epipolar_px = static_cast<float>(std::abs(x1.dot(l)) / ln * right.calibration().fx);
  // Triangulate: z1 x1 = z0 R x0 + t, least squares in (z0, z1).
  Eigen::Matrix<double, 3, 2> A;
  A.col(0) = R * x0;
  A.col(1) = -x1;
  const Eigen::Vector2d z = A.colPivHouseholderQr().solve(-t);
  if (z[0] > 0 && z[1] > 0) *depth_m = static_cast<float>(z[0]);
}

StereoMatches matchStereo(const Pyramid& left_pyr, const Pyramid& right_pyr, const std::vector<cv::Point2f>& uv0,
                          const CameraModel& left, const CameraModel& right, const Eigen::Isometry3d& T_c1_c0,
                          const StereoOptions& s, const KltOptions& klt, const std::vector<float>* prior_depth_m,
                          float fallback_depth_m) {
  StereoMatches m;
  const size_t n = uv0.size();
  m.ok.assign(n, 0);
  m.epipolar_px.assign(n, std::numeric_limits<float>::quiet_NaN());
  m.depth_m.assign(n, std::numeric_limits<float>::quiet_NaN());
  if (n == 0) {
    return m;
  }
  // Prior: the left ray at the prior depth (or the fallback), seen by the right camera.
  auto has_prior = [&](size_t i) {
    return prior_depth_m && i < prior_depth_m->size() && std::isfinite((*prior_depth_m)[i]);
  };
  const double z_fallback = std::isfinite(fallback_depth_m) ? fallback_depth_m : s.init_depth_m;
  std::vector<cv::Point2f> guess(n);
  for (size_t i = 0; i < n; ++i) {
    guess[i] = uv0[i];
    cv::Point2d xy, uv;
    const double z = has_prior(i) ? (*prior_depth_m)[i] : z_fallback;
    if (left.undistortToNormalised(uv0[i], &xy) &&
        right.project(T_c1_c0 * (Eigen::Vector3d(xy.x, xy.y, 1.0) * z), &uv)) {
      guess[i] = cv::Point2f(static_cast<float>(uv.x), static_cast<float>(uv.y));
    }
  }
  KltOptions stereo_klt = klt;
  stereo_klt.pyramid_levels = std::min(klt.pyramid_levels, s.pyramid_levels);
  // The backward pass (half the KLT work) for every point, except with max_fb_error_px 0 (none:
  // the epipolar and depth checks still apply) and, with tracked_forward_only, for the points
  // with a prior depth: those are held to that depth instead.
  const bool hold_to_prior = s.tracked_forward_only && s.max_fb_error_px > 0;
  auto held = [&](size_t i) { return hold_to_prior && has_prior(i); };
  std::vector<size_t> idx_f, idx_fb;
  for (size_t i = 0; i < n; ++i) (s.max_fb_error_px <= 0 || held(i) ? idx_f : idx_fb).push_back(i);
  m.uv1.assign(n, cv::Point2f());
  std::vector<unsigned char> klt_ok(n, 0);
  auto run = [&](const std::vector<size_t>& idx, bool fb) {
    if (idx.empty()) return;
    std::vector<cv::Point2f> from(idx.size()), init(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      from[k] = uv0[idx[k]];
      init[k] = guess[idx[k]];
    }
    const KltResult r = fb ? trackForwardBackward(left_pyr, right_pyr, from, &init, stereo_klt, s.max_fb_error_px)
                           : trackForward(left_pyr, right_pyr, from, &init, stereo_klt);
    for (size_t k = 0; k < idx.size(); ++k) {
      m.uv1[idx[k]] = r.pts[k];
      klt_ok[idx[k]] = r.ok[k];
    }
  };
  run(idx_f, false);
  run(idx_fb, true);
  for (size_t i = 0; i < n; ++i) {
    // Within 2 px of the edge the KLT window is mostly border padding: not a measurement.
    if (!klt_ok[i] || !right.inImage(m.uv1[i], 2.f)) continue;
    epipolarCheck(left, right, T_c1_c0, uv0[i], m.uv1[i], &m.epipolar_px[i], &m.depth_m[i]);
    const float e = m.epipolar_px[i], z = m.depth_m[i];
    m.ok[i] =
        std::isfinite(e) && e <= s.max_epipolar_px && std::isfinite(z) && z >= s.min_depth_m && z <= s.max_depth_m;
    if (m.ok[i] && held(i)) {
      const float z_prior = (*prior_depth_m)[i];
      m.ok[i] = std::abs(z - z_prior) <= s.max_depth_change * z_prior;
    }
  }
  return m;
}

}  // namespace hvio::frontend
