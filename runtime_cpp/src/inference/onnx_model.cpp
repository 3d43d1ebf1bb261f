#include "hvio/inference/onnx_model.h"

#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#define ORT_API_MANUAL_INIT
#include <onnxruntime_cxx_api.h>
#undef ORT_API_MANUAL_INIT

#include "hvio/core/errors.h"

#ifndef HVIO_DEFAULT_ORT_LIBRARY
#define HVIO_DEFAULT_ORT_LIBRARY "libonnxruntime.so"
#endif

namespace hvio::inference {
namespace {

constexpr int kSupportedContractVersion = 1;
constexpr const char* kContractKey = "hvio.contract";

struct OrtLoader {
  std::once_flag once;
  std::string path;
  std::string version;
  std::string error;
  std::unique_ptr<Ort::Env> env;
};

OrtLoader& loader() {
  static OrtLoader l;
  return l;
}

// dlopen()s ONNX Runtime once per process; later calls reuse it (the first path wins).
Ort::Env& ortEnv(const std::string& requested) {
  OrtLoader& l = loader();
  std::call_once(l.once, [&] {
    std::string path = requested;
    if (path.empty()) {
      const char* env = std::getenv("HVIO_ORT_LIBRARY");
      path = env && *env ? env : HVIO_DEFAULT_ORT_LIBRARY;
    }
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      l.error = "cannot load ONNX Runtime library '" + path + "': " + dlerror() +
                " (set HVIO_ORT_LIBRARY or inference.onnx_library)";
      return;
    }
    using GetApiBaseFn = const OrtApiBase* (*)();
    auto get_api_base = reinterpret_cast<GetApiBaseFn>(dlsym(handle, "OrtGetApiBase"));
    if (!get_api_base) {
      l.error = "'" + path + "' has no OrtGetApiBase: not an ONNX Runtime library";
      return;
    }
    const OrtApiBase* base = get_api_base();
    const OrtApi* api = base->GetApi(ORT_API_VERSION);
    if (!api) {
      l.error = "ONNX Runtime '" + path + "' (version " + base->GetVersionString() + ") does not provide API version " +
                std::to_string(ORT_API_VERSION);
      return;
    }
    Ort::InitApi(api);
    l.path = path;
    l.version = base->GetVersionString();
    l.env = std::make_unique<Ort::Env>(ORT_LOGGING_LEVEL_ERROR, "hvio");
  });
  if (!l.env) throw RuntimeFailure(l.error);
  return *l.env;
}

std::vector<std::int64_t> shapeOf(const nlohmann::json& j, const std::string& field, const std::string& model_path) {
  if (!j.is_array()) throw ModelError(model_path + ": contract field '" + field + "' must be a list");
  std::vector<std::int64_t> shape;
  for (const auto& d : j) {
    if (!d.is_number_integer()) {
      throw ModelError(model_path + ": contract field '" + field + "' has a non-integer dimension " + d.dump());
    }
    shape.push_back(d.get<std::int64_t>());
  }
  return shape;
}

std::vector<TensorSpec> specsOf(const nlohmann::json& root, const std::string& field, const std::string& model_path) {
  if (!root.contains(field) || !root[field].is_array() || root[field].empty()) {
    throw ModelError(model_path + ": contract field '" + field + "' is missing or empty");
  }
  std::vector<TensorSpec> specs;
  for (std::size_t i = 0; i < root[field].size(); ++i) {
    const auto& t = root[field][i];
    const std::string where = field + "[" + std::to_string(i) + "]";
    if (!t.is_object() || !t.contains("name") || !t["name"].is_string()) {
      throw ModelError(model_path + ": contract field '" + where + ".name' is missing");
    }
    if (!t.contains("shape")) {
      throw ModelError(model_path + ": contract field '" + where + ".shape' is missing");
    }
    TensorSpec s;
    s.name = t["name"].get<std::string>();
    s.shape = shapeOf(t["shape"], where + ".shape", model_path);
    s.dtype = t.value("dtype", "float32");
    if (s.dtype != "float32") {
      throw ModelError(model_path + ": contract field '" + where + ".dtype' is '" + s.dtype +
                       "'; only float32 is supported");
    }
    specs.push_back(s);
  }
  return specs;
}

std::string shapeString(const std::vector<std::int64_t>& shape) {
  std::ostringstream os;
  os << "[";
  for (std::size_t i = 0; i < shape.size(); ++i) os << (i ? ", " : "") << shape[i];
  os << "]";
  return os.str();
}

bool shapeMatches(const std::vector<std::int64_t>& declared, const std::vector<std::int64_t>& actual) {
  if (declared.size() != actual.size()) return false;
  for (std::size_t i = 0; i < declared.size(); ++i) {
    if (declared[i] >= 0 && actual[i] >= 0 && declared[i] != actual[i]) return false;
  }
  return true;
}

}  // namespace

std::size_t Tensor::numel() const {
  return std::accumulate(shape.begin(), shape.end(), std::size_t{1},
                         [](std::size_t a, std::int64_t b) { return a * std::size_t(b); });
}

ModelContract parseContract(const std::string& json, const std::string& model_path) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json);
  } catch (const nlohmann::json::exception& e) {
    throw ModelError(model_path + ": metadata '" + kContractKey + "' is not valid JSON: " + e.what());
  }
  if (!root.is_object()) throw ModelError(model_path + ": contract must be a JSON object");
  ModelContract c;
  c.raw_json = json;
  if (!root.contains("contract_version") || !root["contract_version"].is_number_integer()) {
    throw ModelError(model_path + ": contract field 'contract_version' is missing");
  }
  c.contract_version = root["contract_version"].get<int>();
  if (c.contract_version != kSupportedContractVersion) {
    throw ModelError(model_path + ": contract field 'contract_version' is " + std::to_string(c.contract_version) +
                     "; this runtime reads version " + std::to_string(kSupportedContractVersion));
  }
  for (const char* key : {"model_kind", "model_version"}) {
    if (!root.contains(key) || !root[key].is_string() || root[key].get<std::string>().empty()) {
      throw ModelError(model_path + ": contract field '" + key + "' is missing");
    }
  }
  c.model_kind = root["model_kind"].get<std::string>();
  c.model_version = root["model_version"].get<std::string>();
  c.inputs = specsOf(root, "inputs", model_path);
  c.outputs = specsOf(root, "outputs", model_path);
  if (root.contains("class_names")) c.class_names = root["class_names"].get<std::vector<std::string>>();
  if (root.contains("normalisation")) {
    const auto& n = root["normalisation"];
    c.input_mean = n.at("mean").get<std::vector<float>>();
    c.input_std = n.at("std").get<std::vector<float>>();
    if (c.input_mean.size() != c.input_std.size()) {
      throw ModelError(model_path + ": contract field 'normalisation' has " + std::to_string(c.input_mean.size()) +
                       " means but " + std::to_string(c.input_std.size()) + " stds");
    }
    for (float s : c.input_std) {
      if (!(s > 0.f)) throw ModelError(model_path + ": contract field 'normalisation.std' has a non-positive value");
    }
  }
  return c;
}

class OnnxModel::Impl {
 public:
  Impl(const std::string& path, const std::string& expected_kind, const OnnxRuntimeOptions& o) : path_(path) {
    Ort::Env& env = ortEnv(o.library_path);
    Ort::SessionOptions so;
    so.SetIntraOpNumThreads(o.intra_op_threads);
    so.SetInterOpNumThreads(1);
    so.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_ALL);
    try {
      session_ = std::make_unique<Ort::Session>(env, path.c_str(), so);
    } catch (const Ort::Exception& e) {
      throw ModelError(path + ": ONNX Runtime cannot load the model: " + e.what());
    }
    Ort::AllocatorWithDefaultOptions alloc;
    Ort::ModelMetadata meta = session_->GetModelMetadata();
    Ort::AllocatedStringPtr value = meta.LookupCustomMetadataMapAllocated(kContractKey, alloc);
    if (!value)
      throw ModelError(path + ": metadata key '" + std::string(kContractKey) +
                       "' is missing (not exported by hvio export?)");
    contract_ = parseContract(value.get(), path);
    if (!expected_kind.empty() && contract_.model_kind != expected_kind) {
      throw ModelError(path + ": contract field 'model_kind' is '" + contract_.model_kind + "', expected '" +
                       expected_kind + "'");
    }
    checkAgainstGraph(true);
    checkAgainstGraph(false);
    for (const auto& s : contract_.inputs) input_names_.push_back(s.name.c_str());
    for (const auto& s : contract_.outputs) output_names_.push_back(s.name.c_str());
  }

  std::vector<Tensor> run(const std::vector<Tensor>& inputs) const {
    if (inputs.size() != contract_.inputs.size()) {
      throw InputError(path_ + ": got " + std::to_string(inputs.size()) + " inputs, the model takes " +
                       std::to_string(contract_.inputs.size()));
    }
    Ort::MemoryInfo mem = Ort::MemoryInfo::CreateCpu(OrtArenaAllocator, OrtMemTypeDefault);
    std::vector<Ort::Value> values;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      const Tensor& t = inputs[i];
      if (!shapeMatches(contract_.inputs[i].shape, t.shape) || t.data.size() != t.numel()) {
        throw InputError(path_ + ": input '" + contract_.inputs[i].name + "' has shape " + shapeString(t.shape) +
                         ", the contract says " + shapeString(contract_.inputs[i].shape));
      }
      values.push_back(Ort::Value::CreateTensor<float>(mem, const_cast<float*>(t.data.data()), t.data.size(),
                                                       t.shape.data(), t.shape.size()));
    }
    std::vector<Ort::Value> out;
    try {
      out = session_->Run(Ort::RunOptions{nullptr}, input_names_.data(), values.data(), values.size(),
                          output_names_.data(), output_names_.size());
    } catch (const Ort::Exception& e) {
      throw RuntimeFailure(path_ + ": inference failed: " + e.what());
    }
    std::vector<Tensor> result;
    for (auto& v : out) {
      auto info = v.GetTensorTypeAndShapeInfo();
      Tensor t;
      t.shape = info.GetShape();
      const float* p = v.GetTensorData<float>();
      t.data.assign(p, p + info.GetElementCount());
      result.push_back(std::move(t));
    }
    return result;
  }

  const ModelContract& contract() const { return contract_; }

 private:
  void checkAgainstGraph(bool inputs) {
    Ort::AllocatorWithDefaultOptions alloc;
    const auto& specs = inputs ? contract_.inputs : contract_.outputs;
    const std::string field = inputs ? "inputs" : "outputs";
    const std::size_t n = inputs ? session_->GetInputCount() : session_->GetOutputCount();
    if (n != specs.size()) {
      throw ModelError(path_ + ": contract field '" + field + "' lists " + std::to_string(specs.size()) +
                       " tensors, the graph has " + std::to_string(n));
    }
    for (std::size_t i = 0; i < n; ++i) {
      auto name = inputs ? session_->GetInputNameAllocated(i, alloc) : session_->GetOutputNameAllocated(i, alloc);
      auto type = inputs ? session_->GetInputTypeInfo(i) : session_->GetOutputTypeInfo(i);
      const auto shape = type.GetTensorTypeAndShapeInfo().GetShape();
      const std::string where = field + "[" + std::to_string(i) + "]";
      if (specs[i].name != name.get()) {
        throw ModelError(path_ + ": contract field '" + where + ".name' is '" + specs[i].name + "', the graph's is '" +
                         name.get() + "'");
      }
      if (!shapeMatches(specs[i].shape, shape)) {
        throw ModelError(path_ + ": contract field '" + where + ".shape' is " + shapeString(specs[i].shape) +
                         ", the graph's is " + shapeString(shape));
      }
    }
  }

  std::string path_;
  std::unique_ptr<Ort::Session> session_;
  ModelContract contract_;
  std::vector<const char*> input_names_;
  std::vector<const char*> output_names_;
};

OnnxModel::OnnxModel(const std::string& model_path, const std::string& expected_kind, const OnnxRuntimeOptions& options)
    : impl_(std::make_unique<Impl>(model_path, expected_kind, options)) {}
OnnxModel::~OnnxModel() = default;
OnnxModel::OnnxModel(OnnxModel&&) noexcept = default;
OnnxModel& OnnxModel::operator=(OnnxModel&&) noexcept = default;
const ModelContract& OnnxModel::contract() const { return impl_->contract(); }
std::vector<Tensor> OnnxModel::run(const std::vector<Tensor>& inputs) const { return impl_->run(inputs); }
std::string OnnxModel::runtimeLibraryPath() { return loader().path; }
std::string OnnxModel::runtimeVersion() { return loader().version; }

}  // namespace hvio::inference
