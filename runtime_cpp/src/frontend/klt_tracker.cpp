#include "hvio/frontend/klt_tracker.h"

#include <cmath>
#include <limits>

#include <opencv2/video/tracking.hpp>

namespace hvio::frontend {

Pyramid buildPyramid(const cv::Mat& grey, const KltOptions& o, bool with_derivatives) {
  Pyramid pyr;
  cv::buildOpticalFlowPyramid(grey, pyr, cv::Size(o.window_px, o.window_px), o.pyramid_levels, with_derivatives);
  return pyr;
}

KltResult trackForward(const Pyramid& a, const Pyramid& b, const std::vector<cv::Point2f>& from,
                       const std::vector<cv::Point2f>* initial, const KltOptions& o) {
  KltResult r;
  const size_t n = from.size();
  r.fb_error_px.assign(n, std::numeric_limits<float>::infinity());
  r.ok.assign(n, 0);
  r.min_eig.assign(n, std::numeric_limits<float>::quiet_NaN());
  if (n == 0) return r;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, o.max_iterations, o.epsilon);
  std::vector<unsigned char> st;
  std::vector<float> err;
  int flags = 0;
  if (initial != nullptr && initial->size() == n) {
    r.pts = *initial;
    flags = cv::OPTFLOW_USE_INITIAL_FLOW;
  }
  // OpenCV then returns, per point, its level-0 minimum eigenvalue instead of the patch error
  // (no extra work: it is computed to solve the step anyway).
  cv::calcOpticalFlowPyrLK(a, b, from, r.pts, st, err, cv::Size(o.window_px, o.window_px), o.pyramid_levels, crit,
                           flags | cv::OPTFLOW_LK_GET_MIN_EIGENVALS);
  const cv::Size size_b = b[0].size();
  for (size_t i = 0; i < n; ++i) {
    if (!st[i]) continue;
    // OpenCV's value: Scharr derivatives (32 x the gradient) with a 2^-20 scale, divided by the
    // window area: 1024 x the mean of the squared gradient.
    r.min_eig[i] = 1024.f * err[i];
    const cv::Point2f& p = r.pts[i];
    if (!(p.x >= 0.f && p.y >= 0.f && p.x <= size_b.width - 1.f && p.y <= size_b.height - 1.f)) continue;
    r.fb_error_px[i] = 0.f;
    r.ok[i] = 1;
  }
  return r;
}

KltResult trackForwardBackward(const Pyramid& a, const Pyramid& b, const std::vector<cv::Point2f>& from,
                               const std::vector<cv::Point2f>* initial, const KltOptions& o, double max_fb_error_px) {
  KltResult r = trackForward(a, b, from, initial, o);
  const size_t n = from.size();
  if (n == 0) return r;
  // Backward without a prior (the search starts where the forward pass ended): seeding it with
  // the start point would pull the answer towards it and hide the asymmetry we measure.
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, o.max_iterations, o.epsilon);
  std::vector<cv::Point2f> back;
  std::vector<unsigned char> st_b;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(b, a, r.pts, back, st_b, err, cv::Size(o.window_px, o.window_px), o.pyramid_levels, crit, 0);
  for (size_t i = 0; i < n; ++i) {
    if (!r.ok[i]) continue;  // lost forward or left the image
    r.ok[i] = 0;
    r.fb_error_px[i] = std::numeric_limits<float>::infinity();
    if (!st_b[i]) continue;
    const float e = std::hypot(back[i].x - from[i].x, back[i].y - from[i].y);
    r.fb_error_px[i] = e;
    r.ok[i] = e <= max_fb_error_px ? 1 : 0;
  }
  return r;
}

}  // namespace hvio::frontend
