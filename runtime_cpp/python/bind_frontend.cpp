// Python bindings of the front-end: CameraCalibration (project / unproject), the EuRoC
// calibration and ASL image readers, and Frontend (images in, per-frame numpy arrays out).
#include <opencv2/core.hpp>

#include "bindings.h"

#include "hvio/core/errors.h"
#include "hvio/frontend/camera_model.h"
#include "hvio/frontend/frontend.h"
#include "hvio/io/asl_image_reader.h"
#include "hvio/io/euroc_calibration.h"

namespace hvio::python {
namespace {

using hvio::frontend::CameraCalibration;
using hvio::frontend::CameraModel;
using hvio::frontend::Frontend;
using hvio::frontend::FrontendOptions;
using ImageArray = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A numpy image [H, W] or [H, W, 3] (uint8) as a cv::Mat that owns its pixels.
cv::Mat matFrom(const ImageArray& a, const char* name) {
  if (a.ndim() == 2) {
    return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC1,
                   const_cast<std::uint8_t*>(a.data()))
        .clone();
  }
  if (a.ndim() == 3 && a.shape(2) == 3) {
    return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3,
                   const_cast<std::uint8_t*>(a.data()))
        .clone();
  }
  throw hvio::InputError(std::string(name) + " image must be uint8 [H, W] or [H, W, 3], got " +
                         std::to_string(a.ndim()) + " dimensions");
}

Eigen::Matrix3d matrix3From(const DoubleArray& a, const char* name) {
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) {
    throw hvio::InputError(std::string(name) + " must be a 3x3 rotation matrix");
  }
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = a.at(r, c);
  if (!(R * R.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
    throw hvio::InputError(std::string(name) + " is not a rotation matrix (R R^T != I)");
  }
  return R;
}

py::dict resultToPython(const hvio::frontend::FrontendResult& r) {
  const auto& obs = r.features.obs;
  const auto n = static_cast<py::ssize_t>(obs.size());
  py::array_t<std::int64_t> ids(n);
  py::array_t<float> uv0({n, py::ssize_t(2)}), uv1({n, py::ssize_t(2)});
  py::array_t<bool> has_right(n);
  py::array_t<float> evidence({n, py::ssize_t(hvio::FeatureEvidence::kSize)}), weight(n);
  auto iv = ids.mutable_unchecked<1>();
  auto u0 = uv0.mutable_unchecked<2>();
  auto u1 = uv1.mutable_unchecked<2>();
  auto hr = has_right.mutable_unchecked<1>();
  auto ev = evidence.mutable_unchecked<2>();
  auto wv = weight.mutable_unchecked<1>();
  int patch_px = 0;
  for (const auto& o : obs) {
    if (!o.patch.empty()) patch_px = o.patch.rows;
  }
  py::array_t<std::uint8_t> patches({n, py::ssize_t(patch_px), py::ssize_t(patch_px)});
  auto pv = patches.mutable_unchecked<3>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (py::ssize_t i = 0; i < n; ++i) {
    const auto& o = obs[i];
    iv(i) = o.track_id;
    u0(i, 0) = o.uv0.x;
    u0(i, 1) = o.uv0.y;
    hr(i) = o.has_right;
    u1(i, 0) = o.has_right ? o.uv1.x : nan;
    u1(i, 1) = o.has_right ? o.uv1.y : nan;
    const auto e = o.evidence.asArray();
    for (int k = 0; k < hvio::FeatureEvidence::kSize; ++k) ev(i, k) = e[k];
    wv(i) = o.weight;
    for (int y = 0; y < patch_px; ++y)
      for (int x = 0; x < patch_px; ++x) pv(i, y, x) = o.patch.empty() ? 0 : o.patch.at<std::uint8_t>(y, x);
  }
  const auto& s = r.stats;
  py::dict stats;
  stats["tracked"] = s.tracked;
  stats["lost_klt"] = s.lost_klt;
  stats["rejected_fb"] = s.rejected_fb;
  stats["rejected_flow"] = s.rejected_flow;
  stats["rejected_anchor"] = s.rejected_anchor;
  stats["rejected_snr"] = s.rejected_snr;
  stats["rejected_ransac"] = s.rejected_ransac;
  stats["detected"] = s.detected;
  stats["stereo_matched"] = s.stereo_matched;
  stats["stereo_skipped"] = s.stereo_skipped;
  stats["ransac_model"] = s.ransac_model;
  stats["noise_sigma"] = s.noise_sigma;
  stats["parallax_px"] = s.parallax_px;
  stats["tracked_fraction"] = s.tracked_fraction;
  stats["keyframe_reason"] = s.keyframe_reason;
  stats["elapsed_ms"] = s.elapsed_ms;
  stats["cpu_ms"] = s.cpu_ms;
  stats["preprocess_ms"] = s.preprocess_ms;
  stats["klt_ms"] = s.klt_ms;
  stats["ransac_ms"] = s.ransac_ms;
  stats["detect_ms"] = s.detect_ms;
  stats["stereo_ms"] = s.stereo_ms;
  stats["evidence_ms"] = s.evidence_ms;
  py::dict d;
  d["t_ns"] = r.features.t_ns;
  d["track_ids"] = ids;
  d["uv0"] = uv0;
  d["uv1"] = uv1;
  d["has_right"] = has_right;
  d["evidence"] = evidence;
  d["weight"] = weight;
  d["patches"] = patches;
  d["is_keyframe"] = r.features.is_keyframe;
  py::list warnings;
  for (const auto& w : r.warnings) warnings.append(w.message());
  d["warnings"] = warnings;
  d["stats"] = stats;
  return d;
}

FrontendOptions frontendOptionsFrom(const std::string& path) {
  return path.empty() ? FrontendOptions{} : FrontendOptions::fromFile(path);
}

}  // namespace

void bindFrontend(py::module_& m) {
  m.def(
      "set_cv_threads", [](int n) { cv::setNumThreads(n); }, py::arg("n"),
      "Threads of the runtime's OpenCV (not the opencv-python module's): 1 = single-threaded.");

  py::class_<CameraCalibration>(m, "CameraCalibration")
      .def(py::init([](const std::string& name, int width, int height, double fx, double fy, double cx, double cy,
                       const std::string& distortion_model, const std::vector<double>& distortion,
                       const DoubleArray& T_b_c) {
             CameraCalibration c;
             c.name = name;
             c.width = width;
             c.height = height;
             c.fx = fx;
             c.fy = fy;
             c.cx = cx;
             c.cy = cy;
             c.distortion_model = hvio::frontend::distortionModelFromString(distortion_model, "camera " + name);
             const size_t need = c.distortion_model == hvio::frontend::DistortionModel::kNone ? 0 : 4;
             if (distortion.size() != need && !(need == 0 && distortion.size() == 4)) {
               throw hvio::InputError("camera " + name + ": " + distortion_model + " needs " + std::to_string(need) +
                                      " distortion coefficients, got " + std::to_string(distortion.size()));
             }
             for (size_t i = 0; i < distortion.size() && i < 4; ++i) c.distortion[i] = distortion[i];
             if (T_b_c.ndim() != 2 || T_b_c.shape(0) != 4 || T_b_c.shape(1) != 4) {
               throw hvio::InputError("camera " + name + ": T_b_c must be 4x4");
             }
             for (int r = 0; r < 4; ++r)
               for (int k = 0; k < 4; ++k) c.T_b_c(r, k) = T_b_c.at(r, k);
             c.validate();
             return c;
           }),
           py::arg("name"), py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"),
           py::arg("cy"), py::arg("distortion_model"), py::arg("distortion"), py::arg("T_b_c"))
      .def_readonly("name", &CameraCalibration::name)
      .def_readonly("width", &CameraCalibration::width)
      .def_readonly("height", &CameraCalibration::height)
      .def_readonly("fx", &CameraCalibration::fx)
      .def_readonly("fy", &CameraCalibration::fy)
      .def_readonly("cx", &CameraCalibration::cx)
      .def_readonly("cy", &CameraCalibration::cy)
      .def_property_readonly("distortion_model",
                             [](const CameraCalibration& c) { return hvio::frontend::toString(c.distortion_model); })
      .def_property_readonly(
          "distortion",
          [](const CameraCalibration& c) { return std::vector<double>(c.distortion.begin(), c.distortion.end()); })
      .def_property_readonly("T_b_c",
                             [](const CameraCalibration& c) {
                               py::array_t<double> T({4, 4});
                               auto v = T.mutable_unchecked<2>();
                               for (int r = 0; r < 4; ++r)
                                 for (int k = 0; k < 4; ++k) v(r, k) = c.T_b_c(r, k);
                               return T;
                             })
      .def(
          "project",
          [](const CameraCalibration& c, const DoubleArray& p_c) {
            if (p_c.ndim() != 2 || p_c.shape(1) != 3) throw hvio::InputError("project: points must be [N, 3]");
            const CameraModel cam(c);
            const py::ssize_t n = p_c.shape(0);
            py::array_t<double> uv({n, py::ssize_t(2)});
            py::array_t<bool> ok(n);
            auto pv = p_c.unchecked<2>();
            auto uvv = uv.mutable_unchecked<2>();
            auto okv = ok.mutable_unchecked<1>();
            for (py::ssize_t i = 0; i < n; ++i) {
              cv::Point2d q(std::nan(""), std::nan(""));
              okv(i) = cam.project({pv(i, 0), pv(i, 1), pv(i, 2)}, &q);
              uvv(i, 0) = okv(i) ? q.x : std::nan("");
              uvv(i, 1) = okv(i) ? q.y : std::nan("");
            }
            return py::make_tuple(uv, ok);
          },
          py::arg("p_c"), "Points in the camera frame [N, 3] -> (pixels [N, 2], ok [N]).")
      .def(
          "unproject",
          [](const CameraCalibration& c, const DoubleArray& uv) {
            if (uv.ndim() != 2 || uv.shape(1) != 2) throw hvio::InputError("unproject: pixels must be [N, 2]");
            const CameraModel cam(c);
            const py::ssize_t n = uv.shape(0);
            py::array_t<double> b({n, py::ssize_t(3)});
            py::array_t<bool> ok(n);
            auto uvv = uv.unchecked<2>();
            auto bv = b.mutable_unchecked<2>();
            auto okv = ok.mutable_unchecked<1>();
            for (py::ssize_t i = 0; i < n; ++i) {
              Eigen::Vector3d f(std::nan(""), std::nan(""), std::nan(""));
              okv(i) = cam.unproject({uvv(i, 0), uvv(i, 1)}, &f);
              for (int k = 0; k < 3; ++k) bv(i, k) = okv(i) ? f[k] : std::nan("");
            }
            return py::make_tuple(b, ok);
          },
          py::arg("uv"), "Pixels [N, 2] -> (unit bearings in the camera frame [N, 3], ok [N]).");

  m.def("read_euroc_camera", &hvio::io::readEurocCameraYaml, py::arg("path"), py::arg("name") = "",
        "Read an EuRoC mav0/camK/sensor.yaml with the C++ reader.");
  m.def(
      "read_asl_images",
      [](const std::string& cam_dir) {
        const auto list = hvio::io::readAslImageList(cam_dir);
        py::array_t<std::int64_t> t(static_cast<py::ssize_t>(list.frames.size()));
        auto tv = t.mutable_unchecked<1>();
        std::vector<std::string> paths;
        for (size_t i = 0; i < list.frames.size(); ++i) {
          tv(i) = list.frames[i].t_ns;
          paths.push_back(list.frames[i].path);
        }
        return py::make_tuple(t, paths, list.missing_images);
      },
      py::arg("cam_dir"), "Read mav0/camK/data.csv: (t_ns, image paths, number of rows without an image).");
  m.def(
      "frontend_options",
      [](const std::string& path) { return toPython(nlohmann::json::parse(frontendOptionsFrom(path).toJson())); },
      py::arg("path") = "", "Validate a front-end YAML (a 'frontend:' section) with the C++ loader.");

  py::class_<Frontend>(m, "Frontend")
      .def(py::init(
               [](const CameraCalibration& left, std::optional<CameraCalibration> right, const std::string& config) {
                 return Frontend(frontendOptionsFrom(config), left, std::move(right));
               }),
           py::arg("left"), py::arg("right") = py::none(), py::arg("config") = "")
      .def_property_readonly("is_stereo", &Frontend::isStereo)
      .def("reset", &Frontend::reset)
      .def(
          "process_stereo",
          [](Frontend& f, std::int64_t t_ns, const ImageArray& left, const ImageArray& right,
             std::optional<DoubleArray> R_c_prev, bool stereo_on_keyframes_only) {
            const cv::Mat l = matFrom(left, "left"), r = matFrom(right, "right");
            Eigen::Matrix3d R;
            if (R_c_prev) R = matrix3From(*R_c_prev, "R_c_prev");
            hvio::frontend::FrontendResult res;
            {
              py::gil_scoped_release release;
              // As the pipeline runs it (there the estimator's keyframes decide; here the front-end's).
              const Frontend::StereoWanted keyframes_only = [](bool keyframe) { return keyframe; };
              res = f.processStereo(t_ns, l, r, R_c_prev ? &R : nullptr,
                                    stereo_on_keyframes_only ? keyframes_only : Frontend::StereoWanted{});
            }
            return resultToPython(res);
          },
          py::arg("t_ns"), py::arg("left"), py::arg("right"), py::arg("R_c_prev") = py::none(),
          py::arg("stereo_on_keyframes_only") = false)
      .def(
          "process_mono",
          [](Frontend& f, std::int64_t t_ns, const ImageArray& image, std::optional<DoubleArray> R_c_prev) {
            const cv::Mat img = matFrom(image, "mono");
            Eigen::Matrix3d R;
            if (R_c_prev) R = matrix3From(*R_c_prev, "R_c_prev");
            hvio::frontend::FrontendResult res;
            {
              py::gil_scoped_release release;
              res = f.processMono(t_ns, img, R_c_prev ? &R : nullptr);
            }
            return resultToPython(res);
          },
          py::arg("t_ns"), py::arg("image"), py::arg("R_c_prev") = py::none());
}

}  // namespace hvio::python
