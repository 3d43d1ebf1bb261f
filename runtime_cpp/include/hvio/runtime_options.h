// Options of the whole runtime, read from configs/runtime/<name>.yaml (strict: every key
// known, none missing). Python mirrors them in hybrid_vio.config.schema.RuntimeConfig.
#pragma once

#include <string>

#include "hvio/backend/estimator_options.h"
#include "hvio/backend/imu_preintegration.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/inference/onnx_model.h"

namespace hvio {

struct SmootherOptions {
  double lag_s = 2.0;  ///< fixed-lag window length, seconds (method.md M5)
};

struct RuntimeOptions {
  std::string name;  ///< config name, echoed into run.json
  backend::ImuNoiseOptions imu;
  SmootherOptions smoother;
  frontend::FrontendOptions frontend;
  backend::EstimatorOptions estimator;
  inference::OnnxRuntimeOptions inference;

  /// Throws ConfigError naming the file and key.
  static RuntimeOptions fromFile(const std::string& path);
  /// Every resolved value, as JSON (echoed into run.json and printed by hvio-run).
  std::string toJson() const;
};

}  // namespace hvio
