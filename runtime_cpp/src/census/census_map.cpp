#include "hvio/census/census_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>

namespace hvio::census {

namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  double m = v[v.size() / 2];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + v.size() / 2));
  return m;
}

// Robust spread (MAD as a sigma) of depths around their median.
double spreadOf(const std::vector<double>& v, double m) {
  std::vector<double> dev;
  for (double x : v) dev.push_back(std::abs(x - m));
  return 1.4826 * median(dev);
}

bool inside(const std::array<float, 4>& b, const cv::Point2f& uv) {
  return uv.x >= b[0] && uv.x <= b[2] && uv.y >= b[1] && uv.y <= b[3];
}

double iou(const std::array<float, 4>& a, const std::array<float, 4>& b) {
  const double iw = std::max(0.f, std::min(a[2], b[2]) - std::max(a[0], b[0]));
  const double ih = std::max(0.f, std::min(a[3], b[3]) - std::max(a[1], b[1]));
  const double inter = iw * ih;
  const double uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

// `extra_sigma_m`: what the covariances leave out (map error, the point's wander over a long
// animal as the view changes), added to both.
double mahalanobis2(const Eigen::Vector3d& a, const Eigen::Matrix3d& Sa, const Eigen::Vector3d& b,
                    const Eigen::Matrix3d& Sb, double extra_sigma_m) {
  const Eigen::Matrix3d S = Sa + Sb + 2 * extra_sigma_m * extra_sigma_m * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d d = a - b;
  return d.dot(S.ldlt().solve(d));
}

// Information-weighted fusion of two Gaussian estimates.
void fuse(Eigen::Vector3d& p, Eigen::Matrix3d& S, const Eigen::Vector3d& q, const Eigen::Matrix3d& Q) {
  const Eigen::Matrix3d Ip = S.inverse(), Iq = Q.inverse();
  S = (Ip + Iq).inverse();
  p = S * (Ip * p + Iq * q);
}

bool disjoint(const std::vector<int>& a, const std::vector<int>& b) {
  for (int x : a)
    if (std::find(b.begin(), b.end(), x) != b.end()) return false;
  return true;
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

gtsam::Pose3 Corrections::at(TimeNs t_ns) const {
  if (nodes.empty()) return gtsam::Pose3();
  auto it = std::upper_bound(nodes.begin(), nodes.end(), t_ns,
                             [](TimeNs t, const std::pair<TimeNs, gtsam::Pose3>& n) { return t < n.first; });
  return it == nodes.begin() ? nodes.front().second : std::prev(it)->second;  // the first node's before it
}

CensusMap::CensusMap(const CensusOptions& options, const frontend::CameraModel& left)
    : o_(options), cam_(left), T_b_c_(gtsam::Pose3(left.calibration().T_b_c)) {}

bool CensusMap::depthFromStereo(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const {
  std::vector<double> zs;
  for (const auto& s : f.stereo) {
    if (inside(b.box_px, s.uv0) && s.p_c.z() > 0 && s.p_c.z() < o_.max_depth_m) zs.push_back(s.p_c.z());
  }
  if (static_cast<int>(zs.size()) < o_.min_depth_points) return false;
  *z = median(zs);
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
  *z = median(zs);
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
  const double lambda0 = (median(heights) - o.z()) / d.z();  // the ray on a level floor first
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
  // Length: the box's side midpoints on the seabed-parallel plane through the point.
  const Eigen::Vector3d n_c = R.transpose() * Eigen::Vector3d::UnitZ();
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
  out->t_ns = f.t_ns;
  out->p_w = T_w_c.transformFrom(gtsam::Point3(p_c));
  out->cov_w = R * cov_c * R.transpose();
  out->length_m = length;
  out->method = method;
  return true;
}

std::array<float, 4> CensusMap::predictBox(const Track& t, const gtsam::Pose3& T_w_c) const {
  const Eigen::Vector3d p_c = T_w_c.inverse().transformFrom(gtsam::Point3(t.p_w));
  cv::Point2d uv;
  if (p_c.z() <= 0 || !cam_.project(p_c, &uv)) return {0, 0, 0, 0};
  const float hw = 0.5f * (t.last_box[2] - t.last_box[0]), hh = 0.5f * (t.last_box[3] - t.last_box[1]);
  const auto u = static_cast<float>(uv.x), v = static_cast<float>(uv.y);
  return {u - hw, v - hh, u + hw, v + hh};
}

void CensusMap::addObservation(Track& t, const Observation& o, const CensusBox& b) {
  if (t.obs.empty()) {
    t.p_w = o.p_w;
    t.cov_w = o.cov_w;
  } else {
    fuse(t.p_w, t.cov_w, o.p_w, o.cov_w);
  }
  t.obs.push_back(o);
  t.last_box = b.box_px;
}

// Greedy assignment of the frame's detections to the active tracks: best IoU of the box the
// VIO pose predicts first, within the 3D Mahalanobis gate; the rest start tracks.
void CensusMap::associate(int frame, const gtsam::Pose3& T_w_c, std::vector<std::pair<CensusBox, Observation>>& dets) {
  const TimeNs t_now = frames_[frame].t_ns;
  std::vector<int> still;
  for (int k : active_)
    if (nsToSeconds(t_now - tracks_[k].obs.back().t_ns) <= o_.track_max_gap_s) still.push_back(k);
  active_ = still;
  struct Pair {
    double iou;
    int track, det;
  };
  std::vector<Pair> pairs;
  for (int k : active_) {
    const std::array<float, 4> pred = predictBox(tracks_[k], T_w_c);
    for (int j = 0; j < static_cast<int>(dets.size()); ++j) {
      if (dets[j].first.class_id != tracks_[k].class_id) continue;
      const double v = iou(pred, dets[j].first.box_px);
      const double extra = std::hypot(o_.map_sigma_m, o_.length_sigma_frac * dets[j].second.length_m);
      const double d2 = mahalanobis2(tracks_[k].p_w, tracks_[k].cov_w, dets[j].second.p_w, dets[j].second.cov_w, extra);
      if (v >= o_.track_min_iou && d2 <= o_.merge_chi2) pairs.push_back({v, k, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  std::vector<bool> track_used(tracks_.size(), false), det_used(dets.size(), false);
  for (const Pair& p : pairs) {
    if (track_used[p.track] || det_used[p.det]) continue;
    track_used[p.track] = det_used[p.det] = true;
    addObservation(tracks_[p.track], dets[p.det].second, dets[p.det].first);
  }
  for (int j = 0; j < static_cast<int>(dets.size()); ++j) {
    if (det_used[j]) continue;
    Track t;
    t.id = static_cast<int>(tracks_.size());
    t.class_id = dets[j].first.class_id;
    addObservation(t, dets[j].second, dets[j].first);
    tracks_.push_back(std::move(t));
    active_.push_back(tracks_.back().id);
    ++counts_.tracks;
  }
}

void CensusMap::addFrame(const CensusFrame& frame, const std::vector<CensusBox>& boxes) {
  const int k = static_cast<int>(frames_.size());
  frames_.push_back(frame);
  ++counts_.frames;
  const gtsam::Pose3 T_w_c = frame.T_w_b * T_b_c_;
  const auto& cal = cam_.calibration();
  std::vector<std::pair<CensusBox, Observation>> dets;
  for (const CensusBox& b : boxes) {
    ++counts_.boxes;
    const auto& B = b.box_px;
    if (b.score < o_.score_threshold) {
      ++counts_.skipped_score;
      continue;
    }
    if (std::min(B[2] - B[0], B[3] - B[1]) < o_.min_box_px) {
      ++counts_.skipped_small;
      continue;
    }
    // A box cut by the border has a biased centre; the animal is seen whole in another frame.
    if (B[0] < o_.border_px || B[1] < o_.border_px || B[2] > cal.width - o_.border_px ||
        B[3] > cal.height - o_.border_px) {
      ++counts_.skipped_border;
      continue;
    }
    Observation ob;
    if (!backProject(frame, b, &ob)) {
      ++counts_.skipped_no_depth;
      continue;
    }
    ob.frame = k;
    ++counts_.boxes_used;
    ++counts_.depth_methods[toString(ob.method)];
    dets.emplace_back(b, ob);
  }
  associate(k, T_w_c, dets);
  // The view's footprint on the seabed (coverage), then the frame's points go: memory stays flat.
  double z = 0, spread = 0;
  const Eigen::Vector3d centre_ray(0, 0, 1);
  const double floor_z = depthFromPlane(frame, centre_ray, &z, &spread)
                             ? T_w_c.transformFrom(gtsam::Point3(centre_ray * z)).z()
                             : (!footprints_w_.empty() ? floor_z_ : frame.T_w_b.z() - 1.0);
  floor_z_ = floor_z;
  footprints_w_.push_back(footprint(T_w_c, floor_z));
  frames_.back().stereo.clear();
  frames_.back().stereo.shrink_to_fit();
  frames_.back().landmarks_w.clear();
  frames_.back().landmarks_w.shrink_to_fit();
}

// Image border rays on the level floor at floor_z, each no farther than max_depth_m.
std::vector<Eigen::Vector2d> CensusMap::footprint(const gtsam::Pose3& T_w_c, double floor_z) const {
  const auto& c = cam_.calibration();
  const double W = c.width - 1, H = c.height - 1;
  const std::array<std::array<double, 2>, 8> border = {
      {{0, 0}, {0.5 * W, 0}, {W, 0}, {W, 0.5 * H}, {W, H}, {0.5 * W, H}, {0, H}, {0, 0.5 * H}}};
  std::vector<Eigen::Vector2d> poly;
  const Eigen::Vector3d o = T_w_c.translation();
  for (const auto& uv : border) {
    cv::Point2d q;
    if (!cam_.undistortToNormalised({uv[0], uv[1]}, &q)) continue;
    const Eigen::Vector3d r(q.x, q.y, 1.0);
    const Eigen::Vector3d d = T_w_c.rotation().matrix() * r;
    double lambda = o_.max_depth_m;  // depth along the optical axis
    if (d.z() < -1e-6) lambda = std::min(lambda, (floor_z - o.z()) / d.z());
    const Eigen::Vector3d p = o + lambda * d;
    poly.emplace_back(p.x(), p.y());
  }
  return poly;
}

Eigen::Vector3d CensusMap::deform(const Eigen::Vector3d& p_w, const std::vector<int>& frames,
                                  const Corrections& corrections) const {
  // method.md (M6): p' = sum_k w_k T_w_k' T_w_k^-1 p over the keyframes that saw p, Gaussian in distance.
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  double wsum = 0;
  for (int k : frames) {
    const gtsam::Pose3 T_w_c = frames_[k].T_w_b * T_b_c_;
    const double d = (T_w_c.translation() - p_w).norm();
    const double w = std::exp(-0.5 * d * d / (o_.deform_sigma_m * o_.deform_sigma_m)) + 1e-12;
    out += w * corrections.at(frames_[k].t_ns).transformFrom(gtsam::Point3(p_w));
    wsum += w;
  }
  return wsum > 0 ? Eigen::Vector3d(out / wsum) : p_w;
}

// Tracks moved by M6, then merged greedily, closest pair first: same class, never two tracks
// seen in one frame (they are two animals), within the Mahalanobis gate and merge_max_distance_m.
std::vector<Animal> CensusMap::animals(const Corrections& corrections) const {
  std::vector<Animal> clusters;
  for (const Track& t : tracks_) {
    Animal a;
    a.class_id = t.class_id;
    for (const auto& o : t.obs) a.frames.push_back(o.frame);
    a.p_w = o_.deform_on_loop ? deform(t.p_w, a.frames, corrections) : t.p_w;
    a.cov_w = t.cov_w;
    std::vector<double> lengths;
    for (const auto& o : t.obs) lengths.push_back(o.length_m);
    a.length_m = median(lengths);
    a.id = t.id;  // the track, until renumbered
    clusters.push_back(std::move(a));
  }
  std::vector<std::vector<int>> members(clusters.size());
  for (size_t i = 0; i < clusters.size(); ++i) members[i] = {static_cast<int>(i)};
  std::vector<bool> alive(clusters.size(), true);
  for (;;) {
    double best = o_.merge_chi2;
    int bi = -1, bj = -1;
    for (size_t i = 0; i < clusters.size(); ++i) {
      if (!alive[i]) continue;
      for (size_t j = i + 1; j < clusters.size(); ++j) {
        if (!alive[j] || clusters[i].class_id != clusters[j].class_id) continue;
        if ((clusters[i].p_w - clusters[j].p_w).norm() > o_.merge_max_distance_m) continue;
        const double extra =
            std::hypot(o_.map_sigma_m, o_.length_sigma_frac * 0.5 * (clusters[i].length_m + clusters[j].length_m));
        const double d2 = mahalanobis2(clusters[i].p_w, clusters[i].cov_w, clusters[j].p_w, clusters[j].cov_w, extra);
        if (d2 < best && disjoint(clusters[i].frames, clusters[j].frames)) {
          best = d2;
          bi = static_cast<int>(i);
          bj = static_cast<int>(j);
        }
      }
    }
    if (bi < 0) break;
    fuse(clusters[bi].p_w, clusters[bi].cov_w, clusters[bj].p_w, clusters[bj].cov_w);
    clusters[bi].length_m = 0.5 * (clusters[bi].length_m + clusters[bj].length_m);
    clusters[bi].frames.insert(clusters[bi].frames.end(), clusters[bj].frames.begin(), clusters[bj].frames.end());
    members[bi].insert(members[bi].end(), members[bj].begin(), members[bj].end());
    alive[bj] = false;
  }
  std::vector<Animal> out;
  for (size_t i = 0; i < clusters.size(); ++i) {
    if (!alive[i]) continue;
    Animal a = clusters[i];
    std::vector<double> lengths;
    std::map<DepthMethod, int> methods;
    a.first_seen_ns = std::numeric_limits<TimeNs>::max();
    for (int m : members[i]) {
      for (const auto& o : tracks_[m].obs) {
        lengths.push_back(o.length_m);
        ++methods[o.method];
        a.first_seen_ns = std::min(a.first_seen_ns, o.t_ns);
        a.last_seen_ns = std::max(a.last_seen_ns, o.t_ns);
      }
    }
    a.observations = static_cast<int>(lengths.size());
    if (a.observations < o_.min_observations) continue;
    a.length_m = median(lengths);
    a.depth_method = std::max_element(methods.begin(), methods.end(), [](const auto& x, const auto& y) {
                       return x.second < y.second;
                     })->first;
    std::sort(a.frames.begin(), a.frames.end());
    a.id = static_cast<int>(out.size());
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace hvio::census
