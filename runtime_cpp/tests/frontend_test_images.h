// Test helpers shared by the front-end gtests: images moved by a known shift, and a pinhole
// camera (stereo partner at baseline tx along the body x axis).
#pragma once

#include <opencv2/imgproc.hpp>

#include "hvio/frontend/frontend.h"

namespace hvio::frontend::testing {

// The same image moved by (dx, dy) px: out(x) = in(x - d), bicubic.
inline cv::Mat shifted(const cv::Mat& img, double dx, double dy) {
  cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::Mat out;
  cv::warpAffine(img, out, M, img.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  return out;
}

inline CameraCalibration pinhole(int w, int h, double tx = 0.0) {
  CameraCalibration c;
  c.name = tx == 0.0 ? "cam0" : "cam1";
  c.width = w;
  c.height = h;
  c.fx = c.fy = 300.0;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  c.T_b_c(0, 3) = tx;
  return c;
}

}  // namespace hvio::frontend::testing
