// hybrid_vio._runtime.splat_render / splat_backward: the CPU Gaussian rasteriser
// (hvio/splat/rasterizer.h) on numpy arrays; the Python trainer (hybrid_vio/splat/) drives it.
#include <memory>

#include "bindings.h"
#include "hvio/core/errors.h"
#include "hvio/splat/rasterizer.h"

namespace hvio::python {
namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

struct SplatScene {
  DoubleArray means, log_scales, quats, opacity_logits, colours;
  splat::Gaussians view() const {
    splat::Gaussians g;
    g.means = means.data(), g.log_scales = log_scales.data(), g.quats = quats.data();
    g.opacity_logits = opacity_logits.data(), g.colours = colours.data();
    g.n = static_cast<int>(means.shape(0));
    return g;
  }
};

void checkShape(const DoubleArray& a, const char* name, py::ssize_t n, py::ssize_t cols) {
  const bool ok =
      cols == 0 ? (a.ndim() == 1 && a.shape(0) == n) : (a.ndim() == 2 && a.shape(0) == n && a.shape(1) == cols);
  if (!ok)
    throw InputError(std::string("splat: '") + name + "' must be [" + std::to_string(n) +
                     (cols ? ", " + std::to_string(cols) : std::string()) + "] float64");
}

SplatScene sceneFrom(DoubleArray means, DoubleArray log_scales, DoubleArray quats, DoubleArray opacity_logits,
                     DoubleArray colours) {
  if (means.ndim() != 2 || means.shape(1) != 3) throw InputError("splat: 'means' must be [N, 3] float64");
  const py::ssize_t n = means.shape(0);
  checkShape(log_scales, "log_scales", n, 3);
  checkShape(quats, "quats", n, 4);
  checkShape(opacity_logits, "opacity_logits", n, 0);
  checkShape(colours, "colours", n, 3);
  return {means, log_scales, quats, opacity_logits, colours};
}

splat::Camera cameraFrom(int width, int height, const std::array<double, 4>& fxfycxcy, DoubleArray R_cw,
                         DoubleArray t_cw) {
  if (R_cw.size() != 9 || t_cw.size() != 3) throw InputError("splat: 'R_cw' must be [3, 3] and 't_cw' [3]");
  splat::Camera cam;
  cam.width = width, cam.height = height;
  cam.fx = fxfycxcy[0], cam.fy = fxfycxcy[1], cam.cx = fxfycxcy[2], cam.cy = fxfycxcy[3];
  std::copy(R_cw.data(), R_cw.data() + 9, cam.R_cw);
  std::copy(t_cw.data(), t_cw.data() + 3, cam.t_cw);
  return cam;
}

struct RenderHandle {
  SplatScene scene;
  splat::Camera cam;
  splat::RenderOptions opt;
  splat::RenderState state;
};

}  // namespace

void bindSplat(py::module_& m) {
  py::class_<RenderHandle, std::shared_ptr<RenderHandle>>(m, "SplatRenderState")
      .def_property_readonly("radius",
                             [](const RenderHandle& h) {
                               return py::array_t<int>(py::ssize_t(h.state.radius.size()), h.state.radius.data());
                             })
      .def_property_readonly("mean2d", [](const RenderHandle& h) {
        return py::array_t<double>({py::ssize_t(h.state.radius.size()), py::ssize_t(2)}, h.state.mean2d.data());
      });
  m.def(
      "splat_render",
      [](DoubleArray means, DoubleArray log_scales, DoubleArray quats, DoubleArray opacity_logits, DoubleArray colours,
         int width, int height, std::array<double, 4> fxfycxcy, DoubleArray R_cw, DoubleArray t_cw,
         std::array<double, 3> background, int threads) {
        auto h = std::make_shared<RenderHandle>();
        h->scene = sceneFrom(means, log_scales, quats, opacity_logits, colours);
        h->cam = cameraFrom(width, height, fxfycxcy, R_cw, t_cw);
        std::copy(background.begin(), background.end(), h->opt.background);
        h->opt.threads = threads;
        std::vector<double> image;
        {
          py::gil_scoped_release release;
          splat::render(h->scene.view(), h->cam, h->opt, image, h->state);
        }
        py::array_t<double> out({py::ssize_t(height), py::ssize_t(width), py::ssize_t(3)});
        std::copy(image.begin(), image.end(), out.mutable_data());
        return py::make_tuple(out, h);
      },
      py::arg("means"), py::arg("log_scales"), py::arg("quats"), py::arg("opacity_logits"), py::arg("colours"),
      py::arg("width"), py::arg("height"), py::arg("fxfycxcy"), py::arg("R_cw"), py::arg("t_cw"),
      py::arg("background") = std::array<double, 3>{0, 0, 0}, py::arg("threads") = 0,
      "Render [H, W, 3] linear RGB of N Gaussians; returns (image, state for splat_backward).");
  m.def(
      "splat_backward",
      [](const std::shared_ptr<RenderHandle>& h, DoubleArray dL_dimage) {
        if (dL_dimage.size() != py::ssize_t(3) * h->cam.width * h->cam.height)
          throw InputError("splat_backward: 'dL_dimage' must be [H, W, 3] of the rendered image");
        splat::GaussianGrads g;
        {
          py::gil_scoped_release release;
          splat::renderBackward(h->scene.view(), h->cam, h->opt, h->state, dL_dimage.data(), g);
        }
        const py::ssize_t n = h->scene.means.shape(0);
        auto arr = [n](const std::vector<double>& v, py::ssize_t cols) {
          py::array_t<double> a = cols ? py::array_t<double>({n, cols}) : py::array_t<double>(n);
          std::copy(v.begin(), v.end(), a.mutable_data());
          return a;
        };
        py::dict out;
        out["means"] = arr(g.means, 3), out["log_scales"] = arr(g.log_scales, 3), out["quats"] = arr(g.quats, 4);
        out["opacity_logits"] = arr(g.opacity_logits, 0), out["colours"] = arr(g.colours, 3);
        out["mean2d"] = arr(g.mean2d, 2);
        return out;
      },
      py::arg("state"), py::arg("dL_dimage"), "Gradients of a loss w.r.t. the Gaussians' parameters.");
}

}  // namespace hvio::python
