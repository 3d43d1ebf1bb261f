#include "hvio/frontend/feature_detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/frontend/image_filter.h"

namespace hvio::frontend {
namespace {

// Points on a grid of min-distance cells, for the "no two features closer than d" test.
class SpacingGrid {
 public:
  SpacingGrid(int width, int height, double d)
      : d_(d), cols_(static_cast<int>(width / d) + 1), rows_(static_cast<int>(height / d) + 1), cells_(cols_ * rows_) {}
  bool free(const cv::Point2f& p) const {
    const int cx = static_cast<int>(p.x / d_), cy = static_cast<int>(p.y / d_);
    for (int y = std::max(0, cy - 1); y <= std::min(rows_ - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cols_ - 1, cx + 1); ++x) {
        for (const auto& q : cells_[y * cols_ + x]) {
          const float dx = q.x - p.x, dy = q.y - p.y;
          if (dx * dx + dy * dy < d_ * d_) return false;
        }
      }
    }
    return true;
  }
  void add(const cv::Point2f& p) {
    const int cx = std::clamp(static_cast<int>(p.x / d_), 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>(p.y / d_), 0, rows_ - 1);
    cells_[cy * cols_ + cx].push_back(p);
  }

 private:
  double d_;
  int cols_, rows_;
  std::vector<std::vector<cv::Point2f>> cells_;
};

struct Candidate {
  cv::Point2f p;
  float response;
};

// Corners of one cell (ROI), in full-image coordinates, best first.
std::vector<Candidate> detectInCell(const cv::Mat& grey, const cv::Rect& cell, int need, const DetectorOptions& o,
                                    int fast_threshold) {
  std::vector<Candidate> out;
  // FAST needs a 3-px ring around each pixel: detect on a slightly larger ROI, keep the cell.
  const cv::Rect padded = (cell + cv::Size(6, 6) - cv::Point(3, 3)) & cv::Rect(0, 0, grey.cols, grey.rows);
  const cv::Mat roi = grey(padded);
  if (o.type == DetectorType::Fast) {
    std::vector<cv::KeyPoint> kps;
    cv::FAST(roi, kps, fast_threshold, true);
    for (const auto& k : kps) {
      const cv::Point2f p(k.pt.x + padded.x, k.pt.y + padded.y);
      if (cell.contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)))) out.push_back({p, k.response});
    }
  } else {
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(roi, corners, std::max(1, 3 * need), o.shi_tomasi_quality, o.min_distance_px);
    float rank = static_cast<float>(corners.size());
    for (const auto& c : corners) {  // returned best first: keep that order as the response
      const cv::Point2f p(c.x + padded.x, c.y + padded.y);
      if (cell.contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)))) out.push_back({p, rank});
      rank -= 1.f;
    }
  }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.response > b.response; });
  return out;
}

}  // namespace

std::vector<cv::Point2f> detectFeatures(const cv::Mat& grey, const std::vector<cv::Point2f>& existing,
                                        const DetectorOptions& o, const CornerGate* gate) {
  std::vector<cv::Point2f> added;
  const bool gated = gate != nullptr && o.min_corner_snr > 0 && !gate->smooth.empty();
  // 7x7 tensor: cheap enough for every candidate that reaches the spacing test.
  auto strong = [&](const cv::Point2f& p) {
    return !gated || cornerSnr(gate->smooth, p, 3, gate->noise_grad_var) >= o.min_corner_snr;
  };
  const int budget = o.max_features - static_cast<int>(existing.size());
  if (budget <= 0) return added;
  const int n_cells = o.grid_cols * o.grid_rows;
  // Pass 1 fills every cell up to an equal share; pass 2 spends what is left of the budget on
  // the strongest remaining corners anywhere (a rounded-up share would run out of budget
  // before the last rows of cells).
  const int quota = std::max(1, o.max_features / n_cells);
  std::vector<Candidate> leftovers;
  const cv::Rect usable(o.border_px, o.border_px, grey.cols - 2 * o.border_px, grey.rows - 2 * o.border_px);
  if (usable.width <= 0 || usable.height <= 0) return added;

  SpacingGrid spacing(grey.cols, grey.rows, o.min_distance_px);
  std::vector<int> count(n_cells, 0);
  auto cellOf = [&](const cv::Point2f& p) {
    const int cx = std::clamp(static_cast<int>((p.x - usable.x) * o.grid_cols / usable.width), 0, o.grid_cols - 1);
    const int cy = std::clamp(static_cast<int>((p.y - usable.y) * o.grid_rows / usable.height), 0, o.grid_rows - 1);
    return cy * o.grid_cols + cx;
  };
  for (const auto& p : existing) {
    spacing.add(p);
    ++count[cellOf(p)];
  }
  for (int cy = 0; cy < o.grid_rows && static_cast<int>(added.size()) < budget; ++cy) {
    for (int cx = 0; cx < o.grid_cols && static_cast<int>(added.size()) < budget; ++cx) {
      const int need = quota - count[cy * o.grid_cols + cx];
      if (need <= 0) continue;
      const int x0 = usable.x + cx * usable.width / o.grid_cols, x1 = usable.x + (cx + 1) * usable.width / o.grid_cols;
      const int y0 = usable.y + cy * usable.height / o.grid_rows,
                y1 = usable.y + (cy + 1) * usable.height / o.grid_rows;
      const cv::Rect cell(x0, y0, x1 - x0, y1 - y0);
      std::vector<Candidate> cands = detectInCell(grey, cell, need, o, o.fast_threshold);
      // Weak texture: a second, more sensitive pass where the first found nothing usable.
      if (cands.empty() && o.type == DetectorType::Fast && o.fast_threshold_min < o.fast_threshold) {
        cands = detectInCell(grey, cell, need, o, o.fast_threshold_min);
      }
      int taken = 0, spare = 0;
      for (const auto& c : cands) {
        if (taken >= need || static_cast<int>(added.size()) >= budget) {
          if (spare++ >= 2 * quota) break;  // enough reserve from one cell
          leftovers.push_back(c);
          continue;
        }
        if (!spacing.free(c.p) || !strong(c.p)) continue;
        spacing.add(c.p);
        added.push_back(c.p);
        ++taken;
      }
    }
  }
  std::stable_sort(leftovers.begin(), leftovers.end(),
                   [](const Candidate& a, const Candidate& b) { return a.response > b.response; });
  for (const auto& c : leftovers) {
    if (static_cast<int>(added.size()) >= budget) break;
    if (!spacing.free(c.p) || !strong(c.p)) continue;
    spacing.add(c.p);
    added.push_back(c.p);
  }
  return added;
}

}  // namespace hvio::frontend
