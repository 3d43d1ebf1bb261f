// Python bindings of the pipeline: the same runAslSequence as `hvio-run run`.
#include "bindings.h"

#include "hvio/pipeline/pipeline.h"

namespace hvio::python {

void bindPipeline(py::module_& m) {
  m.def("run_sequence",
        [](const std::string& sequence_dir, const std::string& config, const std::string& out_dir, double max_duration_s) {
          hvio::pipeline::RunRequest req{sequence_dir, out_dir, config, max_duration_s};
          const auto options = hvio::RuntimeOptions::fromFile(config);
          nlohmann::json summary;
          {
            py::gil_scoped_release release;
            summary = hvio::pipeline::runAslSequence(req, options);
          }
          return toPython(summary);
        },
        py::arg("sequence_dir"), py::arg("config"), py::arg("out_dir"), py::arg("max_duration_s") = 0.0,
        "Front-end + estimator on an ASL folder; writes the run folder and returns run.json's content.");
}

}  // namespace hvio::python
