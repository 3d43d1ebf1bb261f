#include "hvio/frontend/evidence.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace hvio::frontend {

void patchEvidence(const cv::Mat& grey, const cv::Point2f& uv, double noise_sigma, const EvidenceOptions& o,
                   FeatureEvidence* ev) {
  const int r = o.patch_radius_px;
  const int cx = static_cast<int>(std::lround(uv.x)), cy = static_cast<int>(std::lround(uv.y));
  const int x0 = std::max(0, cx - r), x1 = std::min(grey.cols - 1, cx + r);
  const int y0 = std::max(0, cy - r), y1 = std::min(grey.rows - 1, cy + r);
  double sum = 0, sum2 = 0, grad2 = 0;
  int n = 0, n_grad = 0, saturated = 0;
  for (int y = y0; y <= y1; ++y) {
    const uchar* row = grey.ptr<uchar>(y);
    for (int x = x0; x <= x1; ++x) {
      const double v = row[x];
      sum += v;
      sum2 += v * v;
      saturated += row[x] >= o.saturation_level;
      ++n;
      if (x > 0 && x < grey.cols - 1 && y > 0 && y < grey.rows - 1) {
        const double gx = 0.5 * (row[x + 1] - row[x - 1]);
        const double gy = 0.5 * (grey.ptr<uchar>(y + 1)[x] - grey.ptr<uchar>(y - 1)[x]);
        grad2 += gx * gx + gy * gy;
        ++n_grad;
      }
    }
  }
  if (n == 0) return;
  const double mean = sum / n;
  const double var = std::max(0.0, sum2 / n - mean * mean);
  ev->rms_contrast = mean > 1e-9 ? static_cast<float>(std::sqrt(var) / mean) : 0.f;
  ev->gradient_snr = n_grad > 0 ? static_cast<float>(std::sqrt(grad2 / n_grad) / std::max(noise_sigma, 1e-6)) : 0.f;
  ev->patch_mean = static_cast<float>(mean / 255.0);
  ev->patch_saturation = static_cast<float>(saturated) / static_cast<float>(n);
}

cv::Mat exportPatch(const cv::Mat& grey, const cv::Point2f& uv, const EvidenceOptions& o) {
  if (o.export_patch_px <= 0) return {};
  cv::Mat patch;
  cv::getRectSubPix(grey, cv::Size(o.export_patch_px, o.export_patch_px), uv, patch, CV_8U);
  return patch;
}

}  // namespace hvio::frontend
