// hybrid_vio._runtime: the C++ runtime in the Python process. Thin: every function calls the
// same library code as hvio-run; C++ errors become hybrid_vio.errors exceptions.
// One bind_<domain>.cpp per domain registers its functions (python/bindings.h).
#include <cstring>

#include "bindings.h"

#include "hvio/commands.h"
#include "hvio/core/errors.h"
#include "hvio/io/asl_imu_reader.h"

namespace hvio::python {

py::object toPython(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

hvio::RuntimeOptions optionsFrom(const std::string& config_path) {
  if (!config_path.empty()) return hvio::RuntimeOptions::fromFile(config_path);
  hvio::RuntimeOptions defaults;
  defaults.name = "built-in defaults";
  return defaults;
}

}  // namespace hvio::python

using hvio::python::optionsFrom;
using hvio::python::toPython;

namespace {

// A message may quote user bytes that are not UTF-8 (a cut escape in a --set value): decode with
// backslash escapes so the Python error still carries the message instead of a UnicodeDecodeError.
void setError(PyObject* type, const char* what) {
  PyObject* text = PyUnicode_DecodeUTF8(what, static_cast<Py_ssize_t>(std::strlen(what)), "backslashreplace");
  PyErr_SetObject(type, text);
  Py_XDECREF(text);
}

}  // namespace

PYBIND11_MODULE(_runtime, m) {
  m.doc() = "hybrid_vio C++ runtime (estimator, inference) called in process";

  // Map the runtime's typed errors onto the Python package's (one hierarchy, two languages).
  py::module_ errors = py::module_::import("hybrid_vio.errors");
  static py::object input_error = errors.attr("InputError");
  static py::object config_error = errors.attr("ConfigError");
  static py::object model_error = errors.attr("ModelError");
  static py::object runtime_failure = errors.attr("RuntimeFailure");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const hvio::InputError& e) {
      setError(input_error.ptr(), e.what());
    } catch (const hvio::ConfigError& e) {
      setError(config_error.ptr(), e.what());
    } catch (const hvio::ModelError& e) {
      setError(model_error.ptr(), e.what());
    } catch (const hvio::Error& e) {
      setError(runtime_failure.ptr(), e.what());
    }
  });

  m.def("versions", [] { return toPython(hvio::commands::versions()); });
  m.def(
      "preintegrate_asl_imu",
      [](const std::string& imu_csv, std::int64_t t0_ns, std::int64_t t1_ns, const std::string& config,
         const std::array<double, 3>& ba, const std::array<double, 3>& bg) {
        return toPython(hvio::commands::preintegrateAslImu(imu_csv, t0_ns, t1_ns, optionsFrom(config),
                                                           Eigen::Vector3d(ba[0], ba[1], ba[2]),
                                                           Eigen::Vector3d(bg[0], bg[1], bg[2])));
      },
      py::arg("imu_csv"), py::arg("t0_ns"), py::arg("t1_ns"), py::arg("config") = "",
      py::arg("bias_accel") = std::array<double, 3>{0, 0, 0}, py::arg("bias_gyro") = std::array<double, 3>{0, 0, 0});
  m.def(
      "read_asl_imu",
      [](const std::string& path) {
        const auto samples = hvio::io::readAslImuCsv(path);
        const auto n = static_cast<py::ssize_t>(samples.size());
        py::array_t<std::int64_t> t(n);
        py::array_t<double> gyro({n, py::ssize_t(3)}), accel({n, py::ssize_t(3)});
        auto tv = t.mutable_unchecked<1>();
        auto gv = gyro.mutable_unchecked<2>();
        auto av = accel.mutable_unchecked<2>();
        for (py::ssize_t i = 0; i < n; ++i) {
          tv(i) = samples[i].t_ns;
          for (int k = 0; k < 3; ++k) {
            gv(i, k) = samples[i].gyro_b_radps[k];
            av(i, k) = samples[i].accel_b_mps2[k];
          }
        }
        return py::make_tuple(t, gyro, accel);
      },
      py::arg("path"), "Read an ASL imu0/data.csv with the C++ reader: (t_ns, gyro_b_radps, accel_b_mps2).");

  hvio::python::bindConfig(m);
  hvio::python::bindInference(m);
  hvio::python::bindPipeline(m);
  hvio::python::bindFrontend(m);
  hvio::python::bindPerception(m);
  hvio::python::bindSplat(m);  // Gaussian splatting (reconstruction, issue 22)
  hvio::python::bindLoop(m);   // place recognition's vocabulary (loop closure, issue 19)
}
