// Small numeric helpers shared by the census map's files (back-projection, tracking, merging).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "hvio/census/census_map.h"

namespace hvio::census::detail {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  double m = v[v.size() / 2];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + v.size() / 2));
  return m;
}

// `extra_sigma_m`: what the covariances leave out (map error, the point's wander over a long
// animal as the view changes), added to both.
inline double mahalanobis2(const Eigen::Vector3d& a, const Eigen::Matrix3d& Sa, const Eigen::Vector3d& b,
                           const Eigen::Matrix3d& Sb, double extra_sigma_m) {
  const Eigen::Matrix3d S = Sa + Sb + 2 * extra_sigma_m * extra_sigma_m * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d d = a - b;
  return d.dot(S.ldlt().solve(d));
}

// Information-weighted fusion of two Gaussian estimates.
inline void fuse(Eigen::Vector3d& p, Eigen::Matrix3d& S, const Eigen::Vector3d& q, const Eigen::Matrix3d& Q) {
  const Eigen::Matrix3d Ip = S.inverse(), Iq = Q.inverse();
  S = (Ip + Iq).inverse();
  p = S * (Ip * p + Iq * q);
}

// Adds census frame k to sorted runs (frames come in time order: k extends the last run or starts one).
inline void addFrame(FrameRuns& runs, int k) {
  if (!runs.empty() && runs.back().second + 1 >= k) {
    runs.back().second = std::max(runs.back().second, k);
  } else {
    runs.emplace_back(k, k);
  }
}

// The union of two sorted run lists, sorted, touching runs joined.
inline FrameRuns unite(const FrameRuns& a, const FrameRuns& b) {
  FrameRuns all(a);
  all.insert(all.end(), b.begin(), b.end());
  std::sort(all.begin(), all.end());
  FrameRuns out;
  for (const auto& r : all) {
    if (!out.empty() && out.back().second + 1 >= r.first) {
      out.back().second = std::max(out.back().second, r.second);
    } else {
      out.push_back(r);
    }
  }
  return out;
}

// Whether no census frame saw both (two tracks seen in one frame are two animals).
inline bool disjoint(const FrameRuns& a, const FrameRuns& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i].second < b[j].first) {
      ++i;
    } else if (b[j].second < a[i].first) {
      ++j;
    } else {
      return false;
    }
  }
  return true;
}

}  // namespace hvio::census::detail
