// An ONNX model behind a small interface (the engine hidden behind Impl, as sherpa-onnx does).
// ONNX Runtime is loaded at run time with dlopen (ORT_API_MANUAL_INIT), so one binary works
// with the Python wheel's libonnxruntime, a system one, or a Jetson's GPU build.
//
// Every model of the toolkit carries its contract in the ONNX metadata under the key
// "hvio.contract" (JSON, written by export/contract.py; spec in export/CONTRACT.md).
// load() refuses a model whose contract is missing, malformed, of another kind, or that
// disagrees with the graph's real inputs and outputs, naming the broken field.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace hvio::inference {

struct TensorSpec {
  std::string name;
  std::vector<std::int64_t> shape;  ///< -1 for a dynamic dimension
  std::string dtype;                ///< "float32"
};

struct ModelContract {
  int contract_version = 0;
  std::string model_kind;     ///< "reliability_net", "detector", ...
  std::string model_version;  ///< version of the trained model
  std::vector<TensorSpec> inputs;
  std::vector<TensorSpec> outputs;
  std::vector<std::string> class_names;  ///< detector classes; empty otherwise
  std::vector<float> input_mean;         ///< per-channel normalisation (x - mean) / std
  std::vector<float> input_std;
  std::string raw_json;  ///< the metadata string as stored
};

/// A dense float32 tensor, row-major.
struct Tensor {
  std::vector<std::int64_t> shape;
  std::vector<float> data;
  std::size_t numel() const;
};

struct OnnxRuntimeOptions {
  std::string library_path;  ///< empty: $HVIO_ORT_LIBRARY, then the build-time default
  int intra_op_threads = 1;  ///< 1 = single-threaded, as the speed targets are stated
  /// reliability_net for estimator.weight_mode learned; empty: frontend::reliabilityModelPath's default
  std::string reliability_model;
};

class OnnxModel {
 public:
  /// Loads and validates; throws ModelError (bad model/contract) or RuntimeFailure (no ORT).
  OnnxModel(const std::string& model_path, const std::string& expected_kind, const OnnxRuntimeOptions& options = {});
  ~OnnxModel();
  OnnxModel(OnnxModel&&) noexcept;
  OnnxModel& operator=(OnnxModel&&) noexcept;

  const ModelContract& contract() const;
  /// Inputs in contract order; shapes are checked against the contract (InputError).
  std::vector<Tensor> run(const std::vector<Tensor>& inputs) const;

  /// Path of the ONNX Runtime library that was loaded, and its version string.
  static std::string runtimeLibraryPath();
  static std::string runtimeVersion();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

/// Parses the "hvio.contract" JSON; exposed for tests. Throws ModelError naming the field.
ModelContract parseContract(const std::string& json, const std::string& model_path);

}  // namespace hvio::inference
