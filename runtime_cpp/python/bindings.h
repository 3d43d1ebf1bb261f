// Shared helpers of the Python extension and the bind function of each domain.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <nlohmann/json.hpp>
#include <string>

#include "hvio/inference/onnx_model.h"
#include "hvio/runtime_options.h"

namespace py = pybind11;

namespace hvio::python {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

/// JSON document -> Python objects (dict/list/float), through the json module.
py::object toPython(const nlohmann::json& j);
/// A config path -> options; empty path -> built-in defaults.
hvio::RuntimeOptions optionsFrom(const std::string& config_path);

/// A float array (copied, any shape) -> a runtime tensor, and back.
inline hvio::inference::Tensor tensorFrom(const FloatArray& a) {
  hvio::inference::Tensor t;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) t.shape.push_back(a.shape(i));
  t.data.assign(a.data(), a.data() + a.size());
  return t;
}
inline py::array_t<float> arrayFrom(const hvio::inference::Tensor& t) {
  py::array_t<float> a(t.shape);
  std::copy(t.data.begin(), t.data.end(), a.mutable_data());
  return a;
}

// One per domain, each in bind_<domain>.cpp; module.cpp calls them all.
void bindConfig(py::module_& m);
void bindInference(py::module_& m);
void bindPipeline(py::module_& m);
void bindFrontend(py::module_& m);
void bindPerception(py::module_& m);
void bindSplat(py::module_& m);
void bindLoop(py::module_& m);

}  // namespace hvio::python
