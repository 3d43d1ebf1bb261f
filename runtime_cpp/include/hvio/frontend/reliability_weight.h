// The hand-made reliability weight of method.md (M3): w = f(contrast, consistency) in (0, 1].
// It is the baseline the learned weight (reliability_net) must beat.
#pragma once

#include <string>
#include <vector>

#include "hvio/core/features.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/inference/onnx_model.h"

namespace hvio::frontend {

/// method.md (M3), hand-made f. With the evidence e and the parameters p (WeightOptions):
///
///   contrast     c   = s^2 / (s^2 + snr_half^2),                   s = e.gradient_snr
///   consistency  k   = exp(-(e.fb_error_px        / sigma_fb_px)^2       / 2)
///                    * exp(-(e.stereo_residual_px / sigma_stereo_px)^2   / 2)   (1 for mono)
///                    * exp(-(e.reprojection_rms_px / sigma_epipolar_px)^2 / 2)
///                    * (1 - (1 - young_weight) * exp(-(e.track_length - 1) / length_scale_frames))
///   saturation   q   = 1 - e.patch_saturation
///   w = clamp(c * k * q, w_min, 1)
///
/// c is a saturating SNR curve (0.5 at snr_half): turbid, flat patches lose weight. Each
/// consistency term is a Gaussian kernel of a residual in pixels, so sigma_* read as the
/// residual a "good" feature has; a newborn track starts at young_weight and earns trust
/// over length_scale_frames frames. Saturated pixels carry no gradient information.
float handMadeWeight(const FeatureEvidence& e, bool has_stereo, const WeightOptions& p);

/// The names of FeatureEvidence's fields in asArray() order: the learned model's contract
/// (`extra.evidence_features`, reliability_net.model.EVIDENCE_FEATURES) must list exactly these.
const std::vector<std::string>& evidenceFeatureNames();

/// The learned reliability weight of method.md (M3): reliability_net exported to ONNX
/// (export/CONTRACT.md). One ONNX Runtime call per frame on all its observations.
class LearnedWeight {
 public:
  /// Loads `model_path` and checks its contract beyond OnnxModel's common checks: kind
  /// reliability_net, input [-1, F] with F = FeatureEvidence::kSize, output [-1, 1], and
  /// extra.evidence_features equal to evidenceFeatureNames(). ModelError naming what differs.
  LearnedWeight(const std::string& model_path, const inference::OnnxRuntimeOptions& options);

  /// Sets every observation's weight from its evidence, in one batch (no call when empty):
  /// w = w^(1 - share) * w_net^share, w the hand-made weight the front-end set (share 1: w_net).
  void apply(std::vector<FeatureObs>* obs, double share = 1.0) const;
  /// The weights of raw evidence rows [N, F] (row-major), N = rows.size() / F.
  std::vector<float> weights(const std::vector<float>& rows) const;

  const inference::ModelContract& contract() const { return model_.contract(); }

 private:
  inference::OnnxModel model_;
};

/// The model weight_mode learned loads: `configured` if set, else $HVIO_RELIABILITY_MODEL,
/// else the build-time default (the repository's models/reliability/reliability.onnx).
std::string reliabilityModelPath(const std::string& configured);

}  // namespace hvio::frontend
