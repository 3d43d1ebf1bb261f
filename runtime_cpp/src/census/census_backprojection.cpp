// The census map's back-projection (docs/census.md, "How it works" 3): a box to a 3D point with a
// covariance and a length, at a depth from the frame's stereo points, else the map's landmarks,
// else the local seabed plane; and each census frame's footprint on the seabed (coverage).
#include <Eigen/Eigenvalues>

#include "census_math.h"
#include "hvio/census/census_map.h"

namespace hvio::census {

namespace {

// Robust spread (MAD as a sigma) of depths around their median.
double spreadOf(const std::vector<double>& v, double m) {
  std::vector<double> dev;
  for (double x : v) dev.push_back(std::abs(x - m));
  return 1.4826 * detail::median(dev);
}

bool inside(const std::array<float, 4>& b, const cv::Point2f& uv) {
  return uv.x >= b[0] && uv.x <= b[2] && uv.y >= b[1] && uv.y <= b[3];
}

}  // namespace

const char* toString(DepthMethod method) {
  switch (method) {
    case DepthMethod::kStereo:
      return "stereo";
    case DepthMethod::kLandmarks:
      return "landmarks";
    case DepthMethod::kPlane:
      return "plane";
  }
  return "plane";
}

CensusMap::CensusMap(const CensusOptions& options, const frontend::CameraModel& left)
    : o_(options), cam_(left), T_b_c_(gtsam::Pose3(left.calibration().T_b_c)) {}

bool CensusMap::depthFromStereo(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const {
  std::vector<double> zs;
  for (const auto& s : f.stereo) {
    if (inside(b.box_px, s.uv0) && s.p_c.z() > 0 && s.p_c.z() < o_.max_depth_m) zs.push_back(s.p_c.z());
  }
  if (static_cast<int>(zs.size()) < o_.min_depth_points) return false;
  *z = detail::median(zs);
  *spread = spreadOf(zs, *z);
  return true;
}

bool CensusMap::depthFromLandmarks(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const {
  const gtsam::Pose3 T_c_w = (f.T_w_b * T_b_c_).inverse();
  std::vector<double> zs;
  for (const auto& l : f.landmarks_w) {
    const Eigen::Vector3d p_c = T_c_w.transformFrom(gtsam::Point3(l));
    cv::Point2d uv;
    if (p_c.z() <= 0 || p_c.z() > o_.max_depth_m || !cam_.project(p_c, &uv)) continue;
    if (inside(b.box_px, cv::Point2f(static_cast<float>(uv.x), static_cast<float>(uv.y)))) zs.push_back(p_c.z());
  }
  if (static_cast<int>(zs.size()) < o_.min_depth_points) return false;
  *z = detail::median(zs);
  *spread = spreadOf(zs, *z);
  return true;
}

// The local seabed: a plane through the map's landmarks near where the ray meets the floor.
bool CensusMap::depthFromPlane(const CensusFrame& f, const Eigen::Vector3d& ray_c, double* z, double* spread) const {
  const gtsam::Pose3 T_w_c = f.T_w_b * T_b_c_;
  const Eigen::Vector3d o = T_w_c.translation(), d = T_w_c.rotation().matrix() * ray_c;
  const gtsam::Pose3 T_c_w = T_w_c.inverse();
  std::vector<double> heights;
  for (const auto& l : f.landmarks_w) {
    const Eigen::Vector3d p_c = T_c_w.transformFrom(gtsam::Point3(l));
    if (p_c.z() > 0 && p_c.z() < o_.max_depth_m) heights.push_back(l.z());
  }
  if (heights.size() < 3 || std::abs(d.z()) < 1e-3) return false;
  const double lambda0 = (detail::median(heights) - o.z()) / d.z();  // the ray on a level floor first
  if (!(lambda0 > 0)) return false;
  const Eigen::Vector3d q = o + lambda0 * d;
  std::vector<Eigen::Vector3d> near;
  for (const auto& l : f.landmarks_w)
    if ((l - q).norm() < o_.plane_radius_m) near.push_back(l);
  if (near.size() < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : near) c += p;
  c /= static_cast<double>(near.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : near) C += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (std::abs(n.z()) < 0.7) n = Eigen::Vector3d::UnitZ();  // a wall or a line of points: take a level floor
  const double denom = n.dot(d);
  if (std::abs(denom) < 1e-6) return false;
  const double lambda = n.dot(c - o) / denom;
  if (!(lambda > 0)) return false;
  *z = lambda;  // ray_c has z = 1: lambda is the depth
  *spread = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / static_cast<double>(near.size())) + 0.02;
  return *z < o_.max_depth_m;
}

// Length: the box's side midpoints on the seabed-parallel plane through the point p_c.
double CensusMap::lengthOnSeabed(const std::array<float, 4>& B, const Eigen::Vector3d& p_c,
                                 const Eigen::Matrix3d& R_w_c) const {
  const Eigen::Vector3d n_c = R_w_c.transpose() * Eigen::Vector3d::UnitZ();
  auto onPlane = [&](double u, double v, Eigen::Vector3d* p) {
    cv::Point2d q;
    if (!cam_.undistortToNormalised({u, v}, &q)) return false;
    const Eigen::Vector3d r(q.x, q.y, 1.0);
    const double den = n_c.dot(r);
    if (std::abs(den) < 1e-6) return false;
    *p = r * (n_c.dot(p_c) / den);
    return true;
  };
  const double um = 0.5 * (B[0] + B[2]), vm = 0.5 * (B[1] + B[3]);
  Eigen::Vector3d l, r, t, btm;
  double length = 0;
  if (onPlane(B[0], vm, &l) && onPlane(B[2], vm, &r)) length = (r - l).norm();
  if (onPlane(um, B[1], &t) && onPlane(um, B[3], &btm)) length = std::max(length, (btm - t).norm());
  return length;
}

bool CensusMap::backProject(const CensusFrame& f, const CensusBox& b, Observation* out) const {
  const auto& B = b.box_px;
  cv::Point2d xy;
  if (!cam_.undistortToNormalised({0.5 * (B[0] + B[2]), 0.5 * (B[1] + B[3])}, &xy)) return false;
  const Eigen::Vector3d ray_c(xy.x, xy.y, 1.0);
  double z = 0, spread = 0;
  DepthMethod method = DepthMethod::kStereo;
  if (!depthFromStereo(f, b, &z, &spread)) {
    method = DepthMethod::kLandmarks;
    if (!depthFromLandmarks(f, b, &z, &spread)) {
      method = DepthMethod::kPlane;
      if (!depthFromPlane(f, ray_c, &z, &spread)) return false;
    }
  }
  const gtsam::Pose3 T_w_c = f.T_w_b * T_b_c_;
  const Eigen::Matrix3d R = T_w_c.rotation().matrix();
  const Eigen::Vector3d p_c = ray_c * z;
  // Covariance: lateral from the box centre's pixel sigma, along the ray from the depth's spread.
  const double box_px = std::max(B[2] - B[0], B[3] - B[1]);
  const double sigma_lat = z * o_.pixel_sigma_frac * box_px / cam_.calibration().fx;
  const double sigma_ray = spread * ray_c.norm();
  const Eigen::Vector3d e = ray_c.normalized();
  const Eigen::Matrix3d P = e * e.transpose();
  const double floor2 = o_.position_sigma_floor_m * o_.position_sigma_floor_m;
  const Eigen::Matrix3d cov_c = sigma_lat * sigma_lat * (Eigen::Matrix3d::Identity() - P) + sigma_ray * sigma_ray * P +
                                floor2 * Eigen::Matrix3d::Identity();
  out->t_ns = f.t_ns;
  out->p_w = T_w_c.transformFrom(gtsam::Point3(p_c));
  out->cov_w = R * cov_c * R.transpose();
  out->length_m = lengthOnSeabed(B, p_c, R);
  out->method = method;
  return true;
}

// Image border rays on the level floor at floor_z, each no farther than max_depth_m.
std::vector<Eigen::Vector2f> CensusMap::footprint(const gtsam::Pose3& T_w_c, double floor_z) const {
  const auto& c = cam_.calibration();
  const double W = c.width - 1, H = c.height - 1;
  const std::array<std::array<double, 2>, 8> border = {
      {{0, 0}, {0.5 * W, 0}, {W, 0}, {W, 0.5 * H}, {W, H}, {0.5 * W, H}, {0, H}, {0, 0.5 * H}}};
  std::vector<Eigen::Vector2f> poly;
  const Eigen::Vector3d o = T_w_c.translation();
  for (const auto& uv : border) {
    cv::Point2d q;
    if (!cam_.undistortToNormalised({uv[0], uv[1]}, &q)) continue;
    const Eigen::Vector3d r(q.x, q.y, 1.0);
    const Eigen::Vector3d d = T_w_c.rotation().matrix() * r;
    double lambda = o_.max_depth_m;  // depth along the optical axis
    if (d.z() < -1e-6) lambda = std::min(lambda, (floor_z - o.z()) / d.z());
    const Eigen::Vector3d p = o + lambda * d;
    poly.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return poly;
}

// The view's footprint on the seabed (coverage): the one thing kept per census frame (~100 bytes).
void CensusMap::addFootprint(const CensusFrame& frame) {
  const gtsam::Pose3 T_w_c = frame.T_w_b * T_b_c_;
  double z = 0, spread = 0;
  const Eigen::Vector3d centre_ray(0, 0, 1);
  const double floor_z = depthFromPlane(frame, centre_ray, &z, &spread)
                             ? T_w_c.transformFrom(gtsam::Point3(centre_ray * z)).z()
                             : (!footprints_.empty() ? floor_z_ : frame.T_w_b.z() - 1.0);
  floor_z_ = floor_z;
  footprints_.push_back({frame.t_ns, static_cast<float>(frame.T_w_b.z()), footprint(T_w_c, floor_z)});
}

}  // namespace hvio::census
