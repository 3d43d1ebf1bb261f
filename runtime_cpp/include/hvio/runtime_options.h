// Options of the whole runtime: the built-in defaults (member initialisers of each options
// struct), then a config file and its `base:` chain (configs/runtime/<name>.yaml), then
// `--set section.key=value` overrides. One table per struct (option_table.h) parses, checks
// and echoes every key; Python's view (hybrid_vio.config) is built from the same table.
#pragma once

#include <string>
#include <vector>

#include "hvio/backend/estimator_options.h"
#include "hvio/backend/imu_preintegration.h"
#include "hvio/census/census_options.h"
#include "hvio/core/option_table.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/inference/onnx_model.h"
#include "hvio/loop/loop_options.h"

namespace hvio {

struct SmootherOptions {
  double lag_s = 2.0;  ///< fixed-lag window length, seconds (method.md M5)
};

/// How the pipeline treats the streams' clocks (pipeline/pipeline.h).
struct StreamOptions {
  double max_clock_jump_s = 5.0;  ///< a forward step of a clock beyond this starts a new segment
  /// A frame waits at most this much sequence time for the IMU to pass its stamp (an outage):
  /// long enough to see most IMU gaps whole, short enough to bound the frames held.
  double max_frame_wait_s = 3.0;
  int decode_workers = 2;  ///< threads decoding images beside the pipeline thread
  /// Writes features.csv (every observation: pixel, evidence, weight) into the run folder,
  /// the training data of the learned weight (reliability_net/dataset.py).
  bool features_csv = false;
};

struct RuntimeOptions {
  std::string name;  ///< config name, echoed into run.json
  backend::ImuNoiseOptions imu;
  SmootherOptions smoother;
  StreamOptions stream;
  frontend::FrontendOptions frontend;
  backend::EstimatorOptions estimator;
  inference::OnnxRuntimeOptions inference;
  loop::LoopOptions loop;        ///< loop closure (docs/loop_closure.md)
  census::CensusOptions census;  ///< biological census (docs/census.md)

  /// Resolves `path` onto the built-in defaults: a file may say `base: other.yaml` (relative to
  /// itself) and list only what differs. Then each override "section.key=value" in order
  /// (the value read as YAML, same checks as in a file). An empty path: built-in defaults.
  /// Throws ConfigError naming the file and line (or the --set), the key and the value.
  static RuntimeOptions load(const std::string& path, const std::vector<std::string>& overrides = {});
  /// load(path) with no overrides.
  static RuntimeOptions fromFile(const std::string& path) { return load(path); }

  /// Every key of every section, dotted ("estimator.huber_k"), in echo order.
  static const options::Table<RuntimeOptions>& table();
  /// Relations between keys (the rows' ranges hold already); ConfigError naming where the
  /// offending key was set.
  void validate(const options::Origins& at) const;
  /// Every resolved value, as JSON (echoed into run.json and printed by hvio-run).
  std::string toJson() const;
};

}  // namespace hvio
