#include "hvio/frontend/image_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace hvio::frontend {

ImageQuality assessImage(const cv::Mat& grey, const QualityOptions& q, int saturation_level) {
  ImageQuality out;
  // One pass: a 256-bin histogram gives mean, spread and saturation. Four interleaved
  // histograms, summed after, keep equal neighbouring pixels from serialising the increments.
  int hist4[4][256] = {{0}};
  for (int y = 0; y < grey.rows; ++y) {
    const uchar* row = grey.ptr<uchar>(y);
    int x = 0;
    for (; x + 3 < grey.cols; x += 4) {
      ++hist4[0][row[x]];
      ++hist4[1][row[x + 1]];
      ++hist4[2][row[x + 2]];
      ++hist4[3][row[x + 3]];
    }
    for (; x < grey.cols; ++x) ++hist4[0][row[x]];
  }
  int hist[256];
  for (int v = 0; v < 256; ++v) hist[v] = hist4[0][v] + hist4[1][v] + hist4[2][v] + hist4[3][v];
  double n = 0, sum = 0, sum2 = 0, saturated = 0;
  for (int v = 0; v < 256; ++v) {
    n += hist[v];
    sum += static_cast<double>(v) * hist[v];
    sum2 += static_cast<double>(v) * v * hist[v];
    if (v >= saturation_level) saturated += hist[v];
  }
  out.mean = n > 0 ? sum / n : 0.0;
  out.std = n > 0 ? std::sqrt(std::max(0.0, sum2 / n - out.mean * out.mean)) : 0.0;
  out.saturated_fraction = n > 0 ? saturated / n : 0.0;
  out.noise_sigma = estimateNoiseSigma(grey);
  char buf[200];
  if (out.std < q.min_image_std) {
    std::snprintf(buf, sizeof buf, "uniform image (mean %.1f, std %.2f grey levels < %.2f)", out.mean, out.std,
                  q.min_image_std);
    out.degenerate = true;
    out.reason = buf;
  } else if (out.saturated_fraction > q.max_saturated_fraction) {
    std::snprintf(buf, sizeof buf, "saturated image (%.1f %% of pixels >= %d, limit %.1f %%)",
                  100.0 * out.saturated_fraction, saturation_level, 100.0 * q.max_saturated_fraction);
    out.degenerate = true;
    out.reason = buf;
  } else if (out.std < q.min_signal_to_noise * out.noise_sigma) {
    // A near-black frame under gain (a blackout) still has a noise std of several grey levels:
    // FAST would find corners in the noise. Its spread is no larger than the noise itself.
    std::snprintf(buf, sizeof buf, "no signal above noise (std %.2f vs noise sigma %.2f grey levels, ratio < %.2f)",
                  out.std, out.noise_sigma, q.min_signal_to_noise);
    out.degenerate = true;
    out.reason = buf;
  }
  return out;
}

double estimateNoiseSigma(const cv::Mat& grey) {
  // Kernel N = [1 -2 1; -2 4 -2; 1 -2 1]; sigma = sqrt(pi/2) / (6 (W-2)(H-2)) * sum |I * N|.
  // Every second row is enough for a global estimate and halves the cost.
  const int W = grey.cols, H = grey.rows;
  if (W < 3 || H < 3) return 0.5;
  double sum = 0.0;
  long count = 0;
  for (int y = 1; y < H - 1; y += 2) {
    const uchar* a = grey.ptr<uchar>(y - 1);
    const uchar* b = grey.ptr<uchar>(y);
    const uchar* c = grey.ptr<uchar>(y + 1);
    // Integer sum per row (|v| <= 16 * 255, a row < 2^31): exact, and the compiler vectorises it.
    int row_sum = 0;
    for (int x = 1; x < W - 1; ++x) {
      const int v =
          a[x - 1] - 2 * a[x] + a[x + 1] - 2 * (b[x - 1] - 2 * b[x] + b[x + 1]) + c[x - 1] - 2 * c[x] + c[x + 1];
      row_sum += v < 0 ? -v : v;
    }
    sum += row_sum;
    count += W - 2;
  }
  const double sigma = std::sqrt(M_PI / 2.0) * sum / (6.0 * static_cast<double>(count));
  return std::max(sigma, 0.5);
}

}  // namespace hvio::frontend
