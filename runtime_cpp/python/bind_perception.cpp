// Python bindings of the perception domain: the species detector (hvio/perception/detector.h).
#include "bindings.h"

#include <opencv2/core.hpp>

#include "hvio/core/errors.h"
#include "hvio/perception/detector.h"

namespace hvio::python {
namespace {

using U8Array = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

cv::Mat matFrom(const U8Array& a) {
  if (a.ndim() != 3 || a.shape(2) != 3) {
    throw hvio::InputError("detector: image must be a uint8 array [H, W, 3] in BGR order, got ndim " +
                           std::to_string(a.ndim()));
  }
  // Borrowed view; the detector copies what it needs before returning.
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3,
                 const_cast<std::uint8_t*>(a.data()));
}

}  // namespace

void bindPerception(py::module_& m) {
  using hvio::perception::Detection;
  using hvio::perception::Detector;
  py::class_<Detection>(m, "Detection")
      .def_readonly("t_ns", &Detection::t_ns)
      .def_readonly("class_id", &Detection::class_id)
      .def_readonly("class_name", &Detection::class_name)
      .def_readonly("score", &Detection::score)
      .def_property_readonly(
          "box_px",
          [](const Detection& d) { return py::make_tuple(d.box_px[0], d.box_px[1], d.box_px[2], d.box_px[3]); })
      .def("__repr__",
           [](const Detection& d) { return "Detection(" + d.class_name + ", score=" + std::to_string(d.score) + ")"; });

  py::class_<Detector>(m, "Detector")
      .def(py::init([](const std::string& path, float score_threshold, float iou_threshold, int pre_nms_top_k,
                       int max_detections, int threads) {
             hvio::perception::DetectorOptions o;
             o.score_threshold = score_threshold;
             o.iou_threshold = iou_threshold;
             o.pre_nms_top_k = pre_nms_top_k;
             o.max_detections = max_detections;
             o.runtime.intra_op_threads = threads;
             return Detector(path, o);
           }),
           py::arg("path"), py::arg("score_threshold") = 0.3f, py::arg("iou_threshold") = 0.6f,
           py::arg("pre_nms_top_k") = 1000, py::arg("max_detections") = 100, py::arg("intra_op_threads") = 1)
      .def_property_readonly("class_names", [](const Detector& d) { return d.contract().class_names; })
      .def_property_readonly(
          "input_size",
          [](const Detector& d) { return py::make_tuple(d.contract().input_width, d.contract().input_height); })
      .def_property_readonly("contract_json", [](const Detector& d) { return d.model().contract().raw_json; })
      .def(
          "detect",
          [](const Detector& d, const U8Array& image_bgr, std::int64_t t_ns) {
            cv::Mat mat = matFrom(image_bgr);
            py::gil_scoped_release release;
            return d.detect(mat, t_ns);
          },
          py::arg("image_bgr"), py::arg("t_ns") = 0, "Detections of a BGR uint8 image [H, W, 3], best first.")
      .def(
          "detect_file",
          [](const Detector& d, const std::string& path, std::int64_t t_ns) {
            py::gil_scoped_release release;
            return d.detectFile(path, t_ns);
          },
          py::arg("path"), py::arg("t_ns") = 0, "Reads the image with OpenCV (C++) and detects.")
      .def(
          "preprocess",
          [](const Detector& d, const U8Array& image_bgr) {
            const auto p = d.preprocess(matFrom(image_bgr));
            return py::make_tuple(arrayFrom(p.tensor), p.scale);
          },
          py::arg("image_bgr"), "(input tensor [1, 3, H, W], letterbox scale) as the runtime builds them.")
      .def(
          "infer",
          [](const Detector& d, const FloatArray& input) {
            auto t = tensorFrom(input);
            hvio::inference::Tensor out;
            {
              py::gil_scoped_release release;
              out = d.infer(t);
            }
            return arrayFrom(out);
          },
          py::arg("input"), "Raw output [1, N, 5 + C] of the graph (ONNX Runtime).")
      .def(
          "decode",
          [](const Detector& d, const FloatArray& raw, double scale, int w, int h, std::int64_t t_ns) {
            return d.decode(tensorFrom(raw), scale, w, h, t_ns);
          },
          py::arg("raw"), py::arg("scale"), py::arg("image_width"), py::arg("image_height"), py::arg("t_ns") = 0);
}

}  // namespace hvio::python
