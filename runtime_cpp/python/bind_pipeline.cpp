// Python bindings of the pipeline: `hvio run` streams any reader of the package into the same
// C++ RecordingRun that `hvio-run run` feeds from its ASL source, so both are one code path.
// Waiting calls release the GIL and look at Python's signals, so Ctrl-C stops a run promptly.
#include <atomic>
#include <thread>

#include "bindings.h"
#include "hvio/core/errors.h"
#include "hvio/frontend/camera_model.h"
#include "hvio/pipeline/recording_run.h"

namespace hvio::python {

namespace {

using hvio::pipeline::RecordingRun;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
constexpr int kSignalPollMs = 50;

Eigen::Vector3d vec3(const DoubleArray& a, const char* what) {
  if (a.size() != 3) throw hvio::InputError(std::string(what) + " must have 3 values, got " + std::to_string(a.size()));
  return {a.data()[0], a.data()[1], a.data()[2]};
}

// Pushes one message with the GIL released (the queue may be full and block).
bool push(RecordingRun& run, hvio::pipeline::Message m) {
  py::gil_scoped_release release;
  return run.push(std::move(m));
}

// Waits for a run, polling Python's signal handlers; a KeyboardInterrupt cancels the run first.
py::object finishPolling(RecordingRun& run) {
  while (true) {
    bool done = false;
    {
      py::gil_scoped_release release;
      done = run.waitDone(kSignalPollMs);
    }
    if (done) break;
    if (PyErr_CheckSignals() != 0) {
      run.cancel();
      nlohmann::json ignored;
      {
        py::gil_scoped_release release;
        ignored = run.finish();
      }
      throw py::error_already_set();
    }
  }
  nlohmann::json info;
  {
    py::gil_scoped_release release;
    info = run.finish();
  }
  return toPython(info);
}

hvio::pipeline::RunContext contextFrom(const py::dict& d, const hvio::RuntimeOptions& options) {
  hvio::pipeline::RunContext c;
  c.sequence = d.contains("sequence") ? py::str(d["sequence"]).cast<std::string>() : "";
  c.source_format = d.contains("source_format") ? py::str(d["source_format"]).cast<std::string>() : "";
  c.config_path = d.contains("config_path") ? py::str(d["config_path"]).cast<std::string>() : "";
  if (d.contains("missing_images")) c.missing_images = d["missing_images"].cast<int>();
  c.config = nlohmann::json::parse(options.toJson());
  return c;
}

// Runs the C++ ASL source on a thread of its own while this one watches for Ctrl-C.
py::object runAsl(const std::string& seq, const std::string& config, const std::string& out_dir, double max_s,
                  const std::vector<std::string>& overrides) {
  const auto options = hvio::RuntimeOptions::load(config, overrides);
  std::atomic<bool> stop{false};
  hvio::pipeline::RunRequest req{seq, out_dir, config, max_s, &stop};
  nlohmann::json info;
  std::exception_ptr error;
  std::atomic<bool> done{false};
  std::thread worker([&] {
    try {
      info = hvio::pipeline::runAslSequence(req, options);
    } catch (...) {
      error = std::current_exception();
    }
    done = true;
  });
  bool interrupted = false;
  while (!done) {
    {
      py::gil_scoped_release release;
      std::this_thread::sleep_for(std::chrono::milliseconds(kSignalPollMs));
    }
    if (!interrupted && PyErr_CheckSignals() != 0) {
      interrupted = true;
      stop = true;
    }
  }
  {
    py::gil_scoped_release release;
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
  return toPython(info);
}

}  // namespace

void bindPipeline(py::module_& m) {
  m.def("run_sequence", &runAsl, py::arg("sequence_dir"), py::arg("config"), py::arg("out_dir"),
        py::arg("max_duration_s") = 0.0, py::arg("overrides") = std::vector<std::string>{},
        "Front-end + estimator on an ASL folder (the C++ ASL source, as hvio-run); writes the run folder "
        "and returns run.json's content. Ctrl-C stops it and leaves an interrupted run.");

  py::class_<hvio::pipeline::StagedFolder>(m, "StagedFolder")
      .def(py::init<const std::string&, bool>(), py::arg("final_dir"), py::arg("overwrite") = false)
      .def_property_readonly("path", &hvio::pipeline::StagedFolder::path)
      .def("written", &hvio::pipeline::StagedFolder::written)
      .def("commit", &hvio::pipeline::StagedFolder::commit);

  py::class_<RecordingRun>(m, "RecordingRun",
                           "One run fed message by message (time order) from any reader; writes the run folder.")
      .def(py::init([](const std::string& out_dir, const std::string& config,
                       const std::vector<hvio::frontend::CameraCalibration>& cameras, const py::dict& context,
                       const std::vector<std::string>& overrides) {
             if (cameras.empty() || cameras.size() > 2) {
               throw hvio::InputError("a run needs 1 (mono) or 2 (stereo) cameras, got " +
                                      std::to_string(cameras.size()));
             }
             const auto options = hvio::RuntimeOptions::load(config, overrides);
             hvio::pipeline::RigCalibration rig;
             rig.left = cameras[0];
             if (cameras.size() == 2) rig.right = cameras[1];
             return std::make_unique<RecordingRun>(out_dir, options, rig, contextFrom(context, options));
           }),
           py::arg("out_dir"), py::arg("config"), py::arg("cameras"), py::arg("context"),
           py::arg("overrides") = std::vector<std::string>{})
      .def(
          "push_imu",
          [](RecordingRun& run, std::int64_t t_ns, const DoubleArray& gyro, const DoubleArray& accel) {
            hvio::ImuSample s;
            s.t_ns = t_ns;
            s.gyro_b_radps = vec3(gyro, "gyro_b_radps");
            s.accel_b_mps2 = vec3(accel, "accel_b_mps2");
            return push(run, s);
          },
          py::arg("t_ns"), py::arg("gyro_b_radps"), py::arg("accel_b_mps2"))
      .def(
          "push_pressure",
          [](RecordingRun& run, std::int64_t t_ns, std::optional<double> pressure_pa, std::optional<double> depth_m) {
            hvio::PressureSample s;
            s.t_ns = t_ns;
            if (pressure_pa) s.pressure_pa = *pressure_pa;
            if (depth_m) s.depth_m = *depth_m;
            return push(run, s);
          },
          py::arg("t_ns"), py::arg("pressure_pa"), py::arg("depth_m"))
      .def(
          "push_encoded_image",
          [](RecordingRun& run, std::int64_t t_ns, int cam_id, const py::bytes& data, const std::string& source) {
            hvio::pipeline::ImageMessage img;
            img.t_ns = t_ns;
            img.cam_id = cam_id;
            img.image.source = source;
            const std::string_view view(data);
            img.image.encoded.assign(view.begin(), view.end());
            return push(run, std::move(img));
          },
          py::arg("t_ns"), py::arg("cam_id"), py::arg("data"), py::arg("source"),
          "PNG/JPEG bytes, decoded in the run's decode thread (as the ASL source's files are)")
      .def(
          "push_pixels",
          [](RecordingRun& run, std::int64_t t_ns, int cam_id,
             const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& image,
             const std::string& source) {
            if (image.ndim() != 2 && !(image.ndim() == 3 && image.shape(2) == 3)) {
              throw hvio::InputError(source + ": image must be HxW grey or HxWx3 BGR");
            }
            hvio::pipeline::ImageMessage img;
            img.t_ns = t_ns;
            img.cam_id = cam_id;
            img.image.source = source;
            const int type = image.ndim() == 2 ? CV_8UC1 : CV_8UC3;
            img.image.pixels = cv::Mat(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), type,
                                       const_cast<std::uint8_t*>(image.data()))
                                   .clone();
            return push(run, std::move(img));
          },
          py::arg("t_ns"), py::arg("cam_id"), py::arg("image"), py::arg("source"))
      .def("add_source_notes", &RecordingRun::addSourceNotes, py::arg("notes"), py::arg("missing_images"))
      .def("cancel", &RecordingRun::cancel)
      .def("finish", &finishPolling, "Waits for the pipeline, writes the run folder, returns run.json's content.");
}

}  // namespace hvio::python
