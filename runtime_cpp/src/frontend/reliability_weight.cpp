#include "hvio/frontend/reliability_weight.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "hvio/core/errors.h"

#ifndef HVIO_DEFAULT_RELIABILITY_MODEL
#define HVIO_DEFAULT_RELIABILITY_MODEL "models/reliability/reliability.onnx"
#endif

namespace hvio::frontend {

float handMadeWeight(const FeatureEvidence& e, bool has_stereo, const WeightOptions& p) {
  // method.md (M3); the formula is written out in reliability_weight.h.
  const double s2 = static_cast<double>(e.gradient_snr) * e.gradient_snr;
  const double contrast = s2 / (s2 + p.snr_half * p.snr_half);
  auto kernel = [](double r, double sigma) { return std::exp(-0.5 * (r / sigma) * (r / sigma)); };
  double consistency = kernel(e.fb_error_px, p.sigma_fb_px) * kernel(e.reprojection_rms_px, p.sigma_epipolar_px);
  if (has_stereo) consistency *= kernel(e.stereo_residual_px, p.sigma_stereo_px);
  const double age = std::max(0.0, static_cast<double>(e.track_length) - 1.0);
  consistency *= 1.0 - (1.0 - p.young_weight) * std::exp(-age / p.length_scale_frames);
  const double saturation = 1.0 - std::clamp(static_cast<double>(e.patch_saturation), 0.0, 1.0);
  const double w = contrast * consistency * saturation;
  return static_cast<float>(std::clamp(std::isfinite(w) ? w : 0.0, p.w_min, 1.0));
}

const std::vector<std::string>& evidenceFeatureNames() {
  // FeatureEvidence::asArray()'s order (core/features.h).
  static const std::vector<std::string> names = {"rms_contrast", "gradient_snr",       "fb_error_px",
                                                 "track_length", "stereo_residual_px", "reprojection_rms_px",
                                                 "patch_mean",   "patch_saturation"};
  return names;
}

namespace {

std::string listString(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s + "]";
}

// The reliability_net part of the contract (export/CONTRACT.md) the common checks do not cover.
void checkReliabilityContract(const inference::ModelContract& c, const std::string& path) {
  const auto n = static_cast<std::int64_t>(FeatureEvidence::kSize);
  if (c.inputs.size() != 1 || c.inputs[0].shape != std::vector<std::int64_t>{-1, n}) {
    throw ModelError(path + ": contract field 'inputs' must be one tensor of shape [-1, " + std::to_string(n) + "]");
  }
  if (c.outputs.size() != 1 || c.outputs[0].shape != std::vector<std::int64_t>{-1, 1}) {
    throw ModelError(path + ": contract field 'outputs' must be one tensor of shape [-1, 1]");
  }
  const nlohmann::json root = nlohmann::json::parse(c.raw_json);
  const auto extra = root.find("extra");
  if (extra == root.end() || !extra->contains("evidence_features") || !(*extra)["evidence_features"].is_array()) {
    throw ModelError(path + ": contract field 'extra.evidence_features' is missing");
  }
  const auto listed = (*extra)["evidence_features"].get<std::vector<std::string>>();
  if (listed != evidenceFeatureNames()) {
    throw ModelError(path + ": contract field 'extra.evidence_features' is " + listString(listed) +
                     ", this runtime measures " + listString(evidenceFeatureNames()));
  }
}

}  // namespace

LearnedWeight::LearnedWeight(const std::string& model_path, const inference::OnnxRuntimeOptions& options)
    : model_(model_path, "reliability_net", options) {
  checkReliabilityContract(model_.contract(), model_path);
}

std::vector<float> LearnedWeight::weights(const std::vector<float>& rows) const {
  const std::size_t f = FeatureEvidence::kSize;
  if (rows.empty()) return {};
  inference::Tensor in;
  in.shape = {static_cast<std::int64_t>(rows.size() / f), static_cast<std::int64_t>(f)};
  in.data = rows;
  return model_.run({in})[0].data;
}

void LearnedWeight::apply(std::vector<FeatureObs>* obs, double share) const {
  if (obs->empty()) return;
  std::vector<float> rows;
  rows.reserve(obs->size() * FeatureEvidence::kSize);
  for (const auto& o : *obs) {
    const auto e = o.evidence.asArray();
    rows.insert(rows.end(), e.begin(), e.end());
  }
  const std::vector<float> w = weights(rows);
  for (std::size_t i = 0; i < obs->size(); ++i) {
    float& wi = (*obs)[i].weight;
    // Both weights are in [w_min, 1] (positive), so the geometric mix is too.
    wi = share >= 1.0 ? w[i] : static_cast<float>(std::pow(wi, 1.0 - share) * std::pow(w[i], share));
  }
}

std::string reliabilityModelPath(const std::string& configured) {
  if (!configured.empty()) return configured;
  const char* env = std::getenv("HVIO_RELIABILITY_MODEL");
  return env && *env ? env : HVIO_DEFAULT_RELIABILITY_MODEL;
}

}  // namespace hvio::frontend
