// Python bindings of the inference domain: OnnxModel and model_info.
#include "bindings.h"

#include "hvio/commands.h"
#include "hvio/frontend/reliability_weight.h"
#include "hvio/inference/onnx_model.h"

namespace hvio::python {
void bindInference(py::module_& m) {
  m.def(
      "model_info",
      [](const std::string& model, const std::string& config) {
        return toPython(hvio::commands::modelInfo(model, optionsFrom(config)));
      },
      py::arg("model"), py::arg("config") = "");

  py::class_<hvio::inference::OnnxModel>(m, "OnnxModel")
      .def(py::init([](const std::string& path, const std::string& kind, int threads) {
             hvio::inference::OnnxRuntimeOptions o;
             o.intra_op_threads = threads;
             return hvio::inference::OnnxModel(path, kind, o);
           }),
           py::arg("path"), py::arg("expected_kind") = "", py::arg("intra_op_threads") = 1)
      .def_property_readonly("contract_json", [](const hvio::inference::OnnxModel& m) { return m.contract().raw_json; })
      .def(
          "run",
          [](const hvio::inference::OnnxModel& model, const std::vector<FloatArray>& inputs) {
            std::vector<hvio::inference::Tensor> tensors;
            for (const auto& a : inputs) tensors.push_back(tensorFrom(a));
            std::vector<hvio::inference::Tensor> outputs;
            {
              py::gil_scoped_release release;
              outputs = model.run(tensors);
            }
            py::list result;
            for (auto& t : outputs) {
              py::array_t<float> a(t.shape);
              std::copy(t.data.begin(), t.data.end(), a.mutable_data());
              result.append(a);
            }
            return result;
          },
          py::arg("inputs"));

  // The learned weight exactly as the pipeline computes it (contract checks, one batch).
  py::class_<hvio::frontend::LearnedWeight>(m, "LearnedWeight")
      .def(py::init([](const std::string& path) {
             return std::make_unique<hvio::frontend::LearnedWeight>(path, hvio::inference::OnnxRuntimeOptions{});
           }),
           py::arg("path"))
      .def(
          "weights",
          [](const hvio::frontend::LearnedWeight& w, const FloatArray& evidence) {
            const auto n_features = static_cast<py::ssize_t>(hvio::FeatureEvidence::kSize);
            if (evidence.ndim() != 2 || evidence.shape(1) != n_features) {
              throw hvio::InputError("evidence must be [N, " + std::to_string(n_features) + "] float32");
            }
            std::vector<float> rows(evidence.data(), evidence.data() + evidence.size());
            std::vector<float> out;
            {
              py::gil_scoped_release release;
              out = w.weights(rows);
            }
            py::array_t<float> a(static_cast<py::ssize_t>(out.size()));
            std::copy(out.begin(), out.end(), a.mutable_data());
            return a;
          },
          py::arg("evidence"));
}

}  // namespace hvio::python
