// Mono landmarks eliminated from the window (estimator.mono_landmarks: smart): one GTSAM
// SmartProjectionPoseFactor per track, which triangulates the point itself at each
// linearisation and hands iSAM2 only the Schur complement on the poses that saw it (the
// structureless, MSCKF-like formulation). The camera sits at the calibrated T_b_c
// (body_P_sensor: the factor composes it onto each body pose and chains its Jacobian).
//
// A smart factor cannot grow inside iSAM2: a new view replaces the track's factor with a copy
// that has one more measurement (the old slot is removed in the same update). When a pose it saw
// is marginalised, iSAM2 folds the whole factor into the linear prior and drops it; the track
// then starts afresh. One isotropic noise per factor (from the mean reliability weight of its
// first views) and no Huber: smart factors take neither; the outlier gate is the factor's
// dynamic outlier rejection at max_reprojection_px.
#pragma once

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/slam/SmartProjectionPoseFactor.h>

#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>

namespace hvio::backend {

class SmartLandmarks {
 public:
  using Factor = gtsam::SmartProjectionPoseFactor<gtsam::Cal3_S2>;
  using FactorPtr = boost::shared_ptr<Factor>;

  SmartLandmarks(const gtsam::Cal3_S2::shared_ptr& K, const gtsam::Pose3& T_b_c, double max_depth_m,
                 double max_reprojection_px);

  /// The track's factor where the smoother still holds it at its slot, else nullptr.
  FactorPtr inSmoother(std::int64_t track, const gtsam::NonlinearFactorGraph& smoother_factors) const;
  /// A new factor for `track` with the views (body pose key, pixel) and isotropic `sigma_px`.
  FactorPtr start(std::int64_t track, const std::vector<std::pair<gtsam::Key, gtsam::Point2>>& views, double sigma_px);
  /// A copy of the track's factor with the view added; `*replaced_slot` is the slot of the one
  /// it replaces (to remove in the same update).
  FactorPtr extend(std::int64_t track, gtsam::Key pose_key, const gtsam::Point2& px, std::size_t* replaced_slot);
  /// After the smoother's update: the factors added at positions `added` (graph position, track)
  /// of the update's graph went to the slots `new_indices` (ISAM2Result::newFactorsIndices).
  void noteSlots(const std::vector<std::pair<std::size_t, std::int64_t>>& added,
                 const gtsam::FactorIndices& new_indices);
  /// Forgets tracks whose factor the smoother no longer holds.
  void prune(const gtsam::NonlinearFactorGraph& smoother_factors);
  void clear() { tracks_.clear(); }

  /// Track id and triangulated world point of every factor the smoother holds with a valid point.
  std::vector<std::pair<std::int64_t, gtsam::Point3>> points(const gtsam::NonlinearFactorGraph& smoother_factors) const;
  std::size_t views(std::int64_t track) const;

 private:
  struct Track {
    FactorPtr factor;
    std::optional<std::size_t> slot;  // none until the update that adds it
  };
  gtsam::Cal3_S2::shared_ptr K_;
  gtsam::Pose3 T_b_c_;
  gtsam::SmartProjectionParams params_;
  std::map<std::int64_t, Track> tracks_;
};

}  // namespace hvio::backend
