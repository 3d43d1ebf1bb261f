// The front-end -> back-end boundary (docs/architecture.md): per frame, the tracked features
// with the evidence the reliability weight is computed from (method.md M3).
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/core/conventions.h"

namespace hvio {

/// Evidence of one observation. The order of the fields is the order of
/// reliability_net.model.EVIDENCE_FEATURES (the learned model's input row); keep both equal.
struct FeatureEvidence {
  float rms_contrast = 0.f;         ///< patch intensity std / mean, unitless
  float gradient_snr = 0.f;         ///< patch gradient energy / image noise level
  float fb_error_px = 0.f;          ///< forward-backward KLT error ("perceptual asymmetry"), px
  float track_length = 0.f;         ///< frames the track has lived
  float stereo_residual_px = 0.f;   ///< left-right epipolar residual, px (0 for mono)
  float reprojection_rms_px = 0.f;  ///< history of reprojection residuals of the landmark, px
  float patch_mean = 0.f;           ///< mean patch intensity, 0..1
  float patch_saturation = 0.f;     ///< fraction of saturated patch pixels, 0..1

  static constexpr int kSize = 8;
  std::array<float, kSize> asArray() const {
    return {rms_contrast,       gradient_snr,        fb_error_px, track_length,
            stereo_residual_px, reprojection_rms_px, patch_mean,  patch_saturation};
  }
};

/// A binary descriptor of a feature's left-image patch (ORB's rBRIEF, 256 bits): what the
/// estimator's local map re-finds landmarks by (estimator.map_reuse).
using FeatureDescriptor = std::array<std::uint8_t, 32>;

/// Hamming distance between two 32-byte binary descriptors (ORB rows), bits (0..256).
inline int hammingBits(const std::uint8_t* a, const std::uint8_t* b) {
  int bits = 0;
  for (int i = 0; i < 4; ++i) {
    std::uint64_t x, y;
    std::memcpy(&x, a + 8 * i, 8);
    std::memcpy(&y, b + 8 * i, 8);
    bits += __builtin_popcountll(x ^ y);
  }
  return bits;
}

/// One feature seen in one (stereo) frame.
struct FeatureObs {
  std::int64_t track_id = -1;  ///< stable across frames while the track lives
  cv::Point2f uv0;             ///< pixel in camera 0 (distorted image coordinates)
  cv::Point2f xn0;             ///< camera 0, undistorted normalised plane (x/z, y/z)
  bool has_right = false;
  cv::Point2f uv1;  ///< pixel in camera 1, valid if has_right
  cv::Point2f xn1;  ///< camera 1, undistorted normalised plane, valid if has_right
  FeatureEvidence evidence;
  float weight = 1.f;           ///< reliability w in (0, 1] (uniform, hand-made M3 or learned)
  cv::Mat patch;                ///< small grey patch (CV_8U) for the learned model; may be empty
  bool has_descriptor = false;  ///< descriptor valid (keyframes with estimator.map_reuse only)
  FeatureDescriptor descriptor{};
};

/// Everything the front-end says about one frame.
struct FrameFeatures {
  TimeNs t_ns = 0;
  bool is_keyframe = false;
  std::vector<FeatureObs> obs;
};

}  // namespace hvio
