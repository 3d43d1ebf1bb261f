#include "hvio/runtime_options.h"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace hvio {
namespace {

namespace fs = std::filesystem;
using namespace options;

// A `base:` chain deeper than this is a mistake, not a layout.
constexpr std::size_t kMaxBaseDepth = 8;

// clang-format off
Table<SmootherOptions> smootherRows() {
  return {number("lag_s", &SmootherOptions::lag_s, Bounds::positive(), "fixed-lag window, s (method.md M5); >= 2 estimator.keyframe_interval_s")};
}

Table<StreamOptions> streamRows() {
  using S = StreamOptions;
  return {number("max_clock_jump_s", &S::max_clock_jump_s, Bounds::positive(), "a forward step of a sensor clock beyond this restarts the estimator in a new segment, s"),
          number("max_frame_wait_s", &S::max_frame_wait_s, Bounds::positive(), "longest a frame waits for the IMU to pass its stamp, s; then it is counted, not run"),
          number("decode_workers", &S::decode_workers, Bounds::atLeast(1), "threads decoding images beside the pipeline thread"),
          flag("features_csv", &S::features_csv, "write features.csv (every observation's pixel, evidence and weight) into the run folder")};
}

Table<inference::OnnxRuntimeOptions> inferenceRows() {
  using O = inference::OnnxRuntimeOptions;
  return {text("onnx_library", &O::library_path, "ONNX Runtime library; empty: $HVIO_ORT_LIBRARY, else the onnxruntime wheel's"),
          number("intra_op_threads", &O::intra_op_threads, Bounds::atLeast(1), "ONNX Runtime threads per model"),
          text("reliability_model", &O::reliability_model, "reliability_net ONNX of estimator.weight_mode learned; empty: $HVIO_RELIABILITY_MODEL, else models/reliability/reliability.onnx")};
}
// clang-format on

// The file `base` names, relative to the file that names it.
fs::path basePath(const std::string& file, const YAML::Node& base, const std::vector<fs::path>& chain) {
  const std::string where = yaml::where(file, base);
  const std::string name = yaml::asString(base, where, "base");
  const fs::path p = fs::path(name).is_absolute() ? fs::path(name) : fs::path(file).parent_path() / name;
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(p, ec);
  if (ec || !fs::is_regular_file(resolved)) {
    throw ConfigError(where + ": key 'base' has value '" + name + "': no such file " + p.string());
  }
  if (std::find(chain.begin(), chain.end(), resolved) != chain.end()) {
    throw ConfigError(where + ": key 'base' has value '" + name + "': the chain of bases is a cycle");
  }
  if (chain.size() >= kMaxBaseDepth) {
    throw ConfigError(where + ": key 'base': more than " + std::to_string(kMaxBaseDepth) + " nested bases");
  }
  return resolved;
}

// Applies `file` onto `o`, its base first (so the file's own keys win).
void applyFile(RuntimeOptions& o, Origins& at, const std::string& file, std::vector<fs::path>& chain) {
  const YAML::Node root = yaml::loadFile(file);
  yaml::requireUniqueKeys(root, file, "");
  if (const YAML::Node base = root["base"]) {
    chain.push_back(basePath(file, base, chain));
    applyFile(o, at, chain.back().string(), chain);
  }
  apply(RuntimeOptions::table(), o, root, file, at, {"base"});
}

}  // namespace

const Table<RuntimeOptions>& RuntimeOptions::table() {
  using R = RuntimeOptions;
  static const Table<R> rows = [] {
    Table<R> t{text("name", &R::name, "config name, echoed into run.json")};
    append(t, nest("imu", &R::imu, backend::ImuNoiseOptions::table()));
    append(t, nest("smoother", &R::smoother, smootherRows()));
    append(t, nest("stream", &R::stream, streamRows()));
    append(t, nest("frontend", &R::frontend, frontend::FrontendOptions::table()));
    append(t, nest("estimator", &R::estimator, backend::EstimatorOptions::table()));
    append(t, nest("inference", &R::inference, inferenceRows()));
    append(t, nest("loop", &R::loop, loop::LoopOptions::table()));
    append(t, nest("census", &R::census, census::CensusOptions::table()));
    return t;
  }();
  return rows;
}

RuntimeOptions RuntimeOptions::load(const std::string& path, const std::vector<std::string>& overrides) {
  RuntimeOptions o;
  Origins at;
  if (path.empty()) {
    o.name = "built-in defaults";
  } else {
    std::error_code ec;
    std::vector<fs::path> chain{fs::weakly_canonical(path, ec)};
    applyFile(o, at, path, chain);
  }
  for (const auto& assignment : overrides) applyOverride(table(), o, assignment, at);
  o.validate(at);
  o.estimator.lag_s = o.smoother.lag_s;  // one window length, stated once in smoother.lag_s
  return o;
}

void RuntimeOptions::validate(const Origins& at) const {
  const auto& e = estimator;
  require(e.min_keyframe_interval_s <= e.keyframe_interval_s, at, "estimator.min_keyframe_interval_s",
          e.min_keyframe_interval_s,
          "<= estimator.keyframe_interval_s (" + nlohmann::json(e.keyframe_interval_s).dump() + ")",
          "estimator.keyframe_interval_s");
  require(smoother.lag_s >= 2 * e.keyframe_interval_s, at, "smoother.lag_s", smoother.lag_s,
          ">= 2 estimator.keyframe_interval_s (" + nlohmann::json(e.keyframe_interval_s).dump() + " s)",
          "estimator.keyframe_interval_s");
  frontend.checkRelations(at, "frontend.");
}

std::string RuntimeOptions::toJson() const { return options::toJson(table(), *this).dump(2); }

}  // namespace hvio
