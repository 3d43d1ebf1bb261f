#include "hvio/frontend/flow_consistency.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace hvio::frontend {

std::vector<unsigned char> flowConsistent(const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to,
                                          int k, double max_deviation_px, std::vector<float>* deviation_px,
                                          double fraction) {
  const size_t n = from.size();
  std::vector<unsigned char> ok(n, 1);
  if (deviation_px) deviation_px->assign(n, 0.f);
  if (k < 1 || n < static_cast<size_t>(k) + 1) return ok;
  std::vector<std::pair<float, size_t>> d(n);
  std::vector<float> fx(static_cast<size_t>(k)), fy(static_cast<size_t>(k));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      const float dx = from[j].x - from[i].x, dy = from[j].y - from[i].y;
      d[j] = {j == i ? INFINITY : dx * dx + dy * dy, j};
    }
    std::nth_element(d.begin(), d.begin() + (k - 1), d.end());  // n is small (<= a few hundred)
    for (int m = 0; m < k; ++m) {
      const size_t j = d[m].second;
      fx[m] = to[j].x - from[j].x;
      fy[m] = to[j].y - from[j].y;
    }
    std::nth_element(fx.begin(), fx.begin() + k / 2, fx.end());
    std::nth_element(fy.begin(), fy.begin() + k / 2, fy.end());
    const float dev = std::hypot(to[i].x - from[i].x - fx[k / 2], to[i].y - from[i].y - fy[k / 2]);
    if (deviation_px) (*deviation_px)[i] = dev;
    ok[i] = dev <= max_deviation_px + fraction * std::hypot(fx[k / 2], fy[k / 2]) ? 1 : 0;
  }
  return ok;
}

}  // namespace hvio::frontend
