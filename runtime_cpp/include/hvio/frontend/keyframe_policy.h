// Keyframe decision (method.md M5: keyframes stay in the window, the others are dropped):
// a new keyframe when the view has changed enough (parallax), too many of the last keyframe's
// features were lost (tracked fraction), or too much time has passed.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/core/conventions.h"
#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

struct KeyframeDecision {
  bool is_keyframe = false;
  std::string reason;        ///< "first", "parallax", "tracked_fraction", "interval" or ""
  double parallax_px = 0.0;  ///< median displacement of the common features since the keyframe
  double tracked_fraction = 0.0;
};

class KeyframePolicy {
 public:
  explicit KeyframePolicy(KeyframeOptions o) : o_(o) {}
  /// Decides for the frame at t_ns with these tracks; a keyframe becomes the new reference.
  KeyframeDecision decide(TimeNs t_ns, const std::vector<std::int64_t>& ids, const std::vector<cv::Point2f>& uv);
  void reset() {
    has_keyframe_ = false;
    kf_uv_.clear();
  }

 private:
  KeyframeOptions o_;
  bool has_keyframe_ = false;
  TimeNs kf_t_ns_ = 0;
  std::unordered_map<std::int64_t, cv::Point2f> kf_uv_;
};

}  // namespace hvio::frontend
