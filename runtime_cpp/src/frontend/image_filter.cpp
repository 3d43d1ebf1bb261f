#include "hvio/frontend/image_filter.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace hvio::frontend {
namespace {

int kernelSize(double sigma_px) { return 2 * static_cast<int>(std::ceil(3.0 * sigma_px)) + 1; }

}  // namespace

cv::Mat gaussianPrefilter(const cv::Mat& grey, double sigma_px) {
  if (sigma_px <= 0.0) return grey;
  cv::Mat out;
  const int k = kernelSize(sigma_px);
  cv::GaussianBlur(grey, out, cv::Size(k, k), sigma_px, sigma_px, cv::BORDER_REFLECT_101);
  return out;
}

cv::Mat trackingImage(const cv::Mat& smooth, int highpass_px) {
  cv::Mat out;
  cv::Scalar mean, std;
  if (highpass_px <= 0) {
    cv::meanStdDev(smooth, mean, std);
    const double gain = brightnessGain(std[0]);
    smooth.convertTo(out, CV_8U, gain, 128.0 - gain * mean[0]);
    return out;
  }
  cv::Mat local, diff;
  const int k = 2 * highpass_px + 1;
  cv::blur(smooth, local, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT_101);
  cv::subtract(smooth, local, diff, cv::noArray(), CV_16S);
  cv::meanStdDev(diff, mean, std);
  const double gain = 48.0 / std::max(std[0], 0.25);
  diff.convertTo(out, CV_8U, gain, 128.0 - gain * mean[0]);
  return out;
}

double noiseGradientVariance(double sigma_px) {
  if (sigma_px <= 0.0) return 0.5;
  const int k = kernelSize(sigma_px);
  const cv::Mat g = cv::getGaussianKernel(k, sigma_px, CV_64F);
  double sum_d2 = 0.0, sum_g2 = 0.0;
  for (int i = -1; i <= k; ++i) {  // derivative of the kernel, zero-padded at both ends
    const double a = (i + 1 >= 0 && i + 1 < k) ? g.at<double>(i + 1) : 0.0;
    const double b = (i - 1 >= 0 && i - 1 < k) ? g.at<double>(i - 1) : 0.0;
    sum_d2 += 0.25 * (a - b) * (a - b);
  }
  for (int i = 0; i < k; ++i) sum_g2 += g.at<double>(i) * g.at<double>(i);
  return sum_d2 * sum_g2;
}

double cornerSnr(const cv::Mat& smooth, const cv::Point2f& uv, int r, double noise_grad_var) {
  const int cx = static_cast<int>(std::lround(uv.x)), cy = static_cast<int>(std::lround(uv.y));
  const int x0 = std::max(1, cx - r), x1 = std::min(smooth.cols - 2, cx + r);
  const int y0 = std::max(1, cy - r), y1 = std::min(smooth.rows - 2, cy + r);
  double sxx = 0, syy = 0, sxy = 0;
  int n = 0;
  for (int y = y0; y <= y1; ++y) {
    const uchar* up = smooth.ptr<uchar>(y - 1);
    const uchar* row = smooth.ptr<uchar>(y);
    const uchar* dn = smooth.ptr<uchar>(y + 1);
    for (int x = x0; x <= x1; ++x) {
      const double gx = 0.5 * (row[x + 1] - row[x - 1]), gy = 0.5 * (dn[x] - up[x]);
      sxx += gx * gx;
      syy += gy * gy;
      sxy += gx * gy;
      ++n;
    }
  }
  if (n == 0 || noise_grad_var <= 0) return 0.0;
  sxx /= n;
  syy /= n;
  sxy /= n;
  const double lmin = 0.5 * (sxx + syy) - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  return lmin / noise_grad_var;
}

}  // namespace hvio::frontend
