#include "hvio/backend/triangulation.h"

#include <gtsam/geometry/triangulation.h>

#include <algorithm>

namespace hvio::backend {

std::optional<gtsam::Point3> triangulateTrack(const MonoCameraSet& cams, const gtsam::Point2Vector& px,
                                              double min_depth_m, double max_depth_m, double max_reprojection_px) {
  if (cams.size() < 2 || cams.size() != px.size()) return std::nullopt;
  const gtsam::Unit3 r0 = cams.front().backprojectPointAtInfinity(px.front());
  const gtsam::Unit3 r1 = cams.back().backprojectPointAtInfinity(px.back());
  if (std::acos(std::clamp(r0.dot(r1), -1.0, 1.0)) < kMinTriangulationParallaxRad) return std::nullopt;
  gtsam::Point3 p_w;
  try {
    p_w = gtsam::triangulatePoint3<gtsam::Cal3_S2>(cams, px, 1e-9, true);
  } catch (const std::exception&) {
    return std::nullopt;  // cheirality or degenerate
  }
  for (size_t i = 0; i < cams.size(); ++i) {
    const double d = cams[i].pose().transformTo(p_w).z();
    if (!(d > min_depth_m && d < max_depth_m) || (cams[i].project(p_w) - px[i]).norm() >= max_reprojection_px) {
      return std::nullopt;
    }
  }
  return p_w;
}

}  // namespace hvio::backend
