// Triangulation of a mono track from several views, with the checks the estimator and the mono
// start-up alignment both apply before a landmark enters a graph.
#pragma once

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/geometry/CameraSet.h>
#include <gtsam/geometry/PinholeCamera.h>

#include <cmath>
#include <optional>

namespace hvio::backend {

using MonoCameraSet = gtsam::CameraSet<gtsam::PinholeCamera<gtsam::Cal3_S2>>;

/// The rays of a track's first and last view must differ by this much: with less, the depth is
/// mostly noise.
constexpr double kMinTriangulationParallaxRad = 1.5 * M_PI / 180.0;

/// The point seen at pixels `px` by `cams` (world-from-camera poses), or nothing where the first
/// and last rays have less than kMinTriangulationParallaxRad between them, the triangulation is
/// degenerate or behind a camera, or a view's depth leaves [min_depth_m, max_depth_m] or its
/// reprojection error reaches max_reprojection_px.
std::optional<gtsam::Point3> triangulateTrack(const MonoCameraSet& cams, const gtsam::Point2Vector& px,
                                              double min_depth_m, double max_depth_m, double max_reprojection_px);

}  // namespace hvio::backend
