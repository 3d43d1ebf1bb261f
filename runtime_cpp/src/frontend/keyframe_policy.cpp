#include "hvio/frontend/keyframe_policy.h"

#include <algorithm>
#include <cmath>

namespace hvio::frontend {

KeyframeDecision KeyframePolicy::decide(TimeNs t_ns, const std::vector<std::int64_t>& ids,
                                        const std::vector<cv::Point2f>& uv) {
  KeyframeDecision d;
  if (!has_keyframe_) {
    d.is_keyframe = !ids.empty();
    d.reason = d.is_keyframe ? "first" : "";
    d.tracked_fraction = 1.0;
  } else {
    std::vector<double> shift;
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto it = kf_uv_.find(ids[i]);
      if (it != kf_uv_.end()) shift.push_back(std::hypot(uv[i].x - it->second.x, uv[i].y - it->second.y));
    }
    d.tracked_fraction = kf_uv_.empty() ? 0.0 : static_cast<double>(shift.size()) / kf_uv_.size();
    if (!shift.empty()) {
      std::nth_element(shift.begin(), shift.begin() + shift.size() / 2, shift.end());
      d.parallax_px = shift[shift.size() / 2];
    }
    if (ids.empty()) {
      d.is_keyframe = false;  // nothing to anchor a keyframe on
    } else if (d.parallax_px >= o_.min_parallax_px) {
      d.is_keyframe = true;
      d.reason = "parallax";
    } else if (d.tracked_fraction < o_.min_tracked_fraction) {
      d.is_keyframe = true;
      d.reason = "tracked_fraction";
    } else if (nsToSeconds(t_ns - kf_t_ns_) >= o_.max_interval_s) {
      d.is_keyframe = true;
      d.reason = "interval";
    }
  }
  if (d.is_keyframe) {
    has_keyframe_ = true;
    kf_t_ns_ = t_ns;
    kf_uv_.clear();
    for (size_t i = 0; i < ids.size(); ++i) kf_uv_[ids[i]] = uv[i];
  }
  return d;
}

}  // namespace hvio::frontend
