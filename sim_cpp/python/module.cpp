// hybrid_vio.sim._native: the simulator's per-pixel kernels (ray casting + shading + water,
// marine snow, motion blur, sensor). Not part of the onboard runtime: built only where
// HVIO_BUILD_SIM is ON (the host), never linked into hvio_runtime. Arrays come in as numpy
// (torch tensors through .numpy(), zero-copy), C-contiguous; nothing here links libtorch.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hvio_sim/raycast.h"
#include "hvio_sim/sensor.h"
#include "hvio_sim/snow.h"

namespace py = pybind11;
using namespace hvio::sim;

namespace {

using F32 = py::array_t<float, py::array::c_style>;
using F64 = py::array_t<double, py::array::c_style>;

std::string shapeOf(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + ")";
}

// An array of exactly this dtype, C-contiguous, with this shape (-1: any extent): no silent copy.
template <typename T>
py::array_t<T, py::array::c_style> need(const py::handle& obj, const char* name, std::vector<py::ssize_t> shape) {
  if (!py::isinstance<py::array>(obj)) throw std::invalid_argument(std::string(name) + ": expected a numpy array");
  auto a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<T>()) || !(a.flags() & py::array::c_style))
    throw std::invalid_argument(std::string(name) + ": expected a C-contiguous " +
                                std::string(py::str(py::dtype::of<T>())) + " array, got " +
                                std::string(py::str(a.dtype())) + " " + shapeOf(a));
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape(i) == shape[i];
  if (!ok) {
    std::string want = "(";
    for (size_t i = 0; i < shape.size(); ++i)
      want += (i ? ", " : "") + (shape[i] < 0 ? std::string("*") : std::to_string(shape[i]));
    throw std::invalid_argument(std::string(name) + ": expected shape " + want + "), got " + shapeOf(a));
  }
  return py::array_t<T, py::array::c_style>(a);
}

MapView mapOf(const F32& a) {
  return MapView{a.data(), static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), static_cast<int>(a.shape(2))};
}

template <int N>
void copyN(const py::handle& seq, const char* name, float* dst) {
  auto v = seq.cast<std::vector<float>>();
  if (v.size() != N) throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(N) + " values");
  for (int i = 0; i < N; ++i) dst[i] = v[i];
}

CameraIntrinsics cameraOf(int width, int height, double fx, double fy, double cx, double cy, const std::string& model,
                          const std::vector<double>& dist) {
  CameraIntrinsics c;
  c.width = width, c.height = height, c.fx = fx, c.fy = fy, c.cx = cx, c.cy = cy;
  if (model == "none") {
    c.model = Distortion::kNone;
  } else if (model == "radtan" || model == "equidistant") {
    c.model = model == "radtan" ? Distortion::kRadtan : Distortion::kEquidistant;
    if (dist.size() != 4) throw std::invalid_argument("camera distortion '" + model + "': expected 4 coefficients");
    for (int i = 0; i < 4; ++i) c.k[i] = dist[i];
  } else {
    throw std::invalid_argument("camera distortion model '" + model + "' is not none, radtan or equidistant");
  }
  return c;
}

// A camera's fixed data, with the arrays it points into kept alive.
struct CameraSlot {
  CameraRays rays;
  LightsParams lights;
  BackscatterTable bs;
  std::vector<py::object> keep;
};

class PyRaycaster {
 public:
  PyRaycaster(py::handle height, py::handle albedo0, py::handle albedo2, std::pair<float, float> size_m, float texel_m,
              int newton_steps, py::handle wall, float wall_texel_m, float walls_height_m, float surface_z_m,
              py::handle beta, py::handle veil, py::handle ambient, py::handle tex_freq, py::handle tex_phase) {
    FloorScene f;
    auto h = need<float>(height, "height", {-1, -1, 3});
    auto a0 = need<float>(albedo0, "albedo0", {-1, -1, 3});
    auto a2 = need<float>(albedo2, "albedo2", {-1, -1, 3});
    keep_ = {h, a0, a2};
    f.height = mapOf(h), f.albedo0 = mapOf(a0), f.albedo2 = mapOf(a2);
    f.size_x_m = size_m.first, f.size_y_m = size_m.second, f.texel_m = texel_m;
    if (newton_steps < 1) throw std::invalid_argument("newton_steps must be >= 1");
    f.newton_steps = newton_steps;
    f.walls_height_m = walls_height_m, f.wall_texel_m = wall_texel_m, f.surface_z_m = surface_z_m;
    if (!wall.is_none()) {
      auto w = need<float>(wall, "wall", {-1, -1, 3});
      keep_.push_back(w);
      f.wall = mapOf(w);
    } else if (walls_height_m > 0) {
      throw std::invalid_argument("walls_height_m > 0 needs a wall texture");
    }
    WaterParams wp;
    copyN<3>(beta, "beta_per_m", wp.beta_per_m);
    copyN<3>(veil, "veil_rgb", wp.veil_rgb);
    copyN<3>(ambient, "ambient_rgb", wp.ambient_rgb);
    AnimalTextures tex;
    auto fr = need<float>(tex_freq, "tex_freq", {4, kTexWaves, 3});
    auto ph = need<float>(tex_phase, "tex_phase", {4, kTexWaves});
    std::copy(fr.data(), fr.data() + fr.size(), &tex.freq[0][0][0]);
    std::copy(ph.data(), ph.data() + ph.size(), &tex.phase[0][0]);
    impl_ = std::make_unique<Raycaster>(f, wp, tex);
  }

  int addCamera(py::handle rays_c, py::handle ray_len, int width, int height, float fx, py::handle lamps,
                py::handle lamp_rgb, float intensity, float cone_half_angle_rad, py::handle bs_table, float d_min_m,
                float d_max_m) {
    CameraSlot s;
    const py::ssize_t n = static_cast<py::ssize_t>(width) * height;
    auto r = need<float>(rays_c, "rays_c", {n, 3});
    auto rl = need<float>(ray_len, "ray_len", {n});
    auto lp = need<float>(lamps, "lamps", {-1, 6});
    auto bs = need<float>(bs_table, "bs_table", {-1, -1, -1, 3});
    s.keep = {r, rl, bs};
    s.rays = CameraRays{r.data(), rl.data(), width, height, fx};
    copyN<3>(lamp_rgb, "lamp_rgb", s.lights.colour_rgb);
    s.lights.intensity = intensity, s.lights.cone_half_angle_rad = cone_half_angle_rad;
    for (py::ssize_t i = 0; i < lp.shape(0); ++i) {
      LampParams l;
      for (int k = 0; k < 3; ++k) l.p_c[k] = lp.at(i, k), l.axis_c[k] = lp.at(i, 3 + k);
      s.lights.lamps.push_back(l);
    }
    s.bs = BackscatterTable{
        bs.data(), static_cast<int>(bs.shape(0)), static_cast<int>(bs.shape(1)), static_cast<int>(bs.shape(2)), d_min_m,
        d_max_m};
    cams_.push_back(std::move(s));
    return static_cast<int>(cams_.size()) - 1;
  }

  // Real instances' appearance maps [n, N, N, 6] (see AnimalInView::appearance), indexed by
  // the 7th column of render()'s animals_i; kept alive here.
  void setAppearances(py::handle atlas) {
    auto a = need<float>(atlas, "appearances", {-1, -1, -1, 6});
    if (a.shape(1) != a.shape(2) || a.shape(1) < 2)
      throw std::invalid_argument("appearances: expected square maps [n, N, N, 6], got " + shapeOf(a));
    atlas_ = a;
    has_atlas_ = true;
  }

  py::tuple render(int camera, py::handle R_w_c, py::handle o_w, float ambient_on, float lamps_on, py::handle animals_f,
                   py::handle animals_i, bool true_radiance) {
    if (camera < 0 || camera >= static_cast<int>(cams_.size()))
      throw std::invalid_argument("camera index out of range");
    const CameraSlot& s = cams_[camera];
    FrameState fs;
    auto R = need<float>(R_w_c, "R_w_c", {3, 3});
    std::copy(R.data(), R.data() + 9, fs.R_w_c);
    copyN<3>(o_w, "o_w", fs.o_w);
    fs.ambient_on = ambient_on, fs.lamps_on = lamps_on, fs.clear_water = true_radiance;
    // animals: per row R_w_a (9), c_w (3), semi axes (3), tone_a (3), tone_b (3); cls, id, r0, r1, c0, c1,
    // appearance index (-1: procedural)
    auto af = need<float>(animals_f, "animals_f", {-1, 21});
    auto ai = need<std::int32_t>(animals_i, "animals_i", {af.shape(0), 7});
    const py::ssize_t n_app = has_atlas_ ? atlas_.shape(0) : 0;
    const int app_n = has_atlas_ ? static_cast<int>(atlas_.shape(1)) : 0;
    std::vector<AnimalInView> animals(af.shape(0));
    const int W = s.rays.width, H = s.rays.height;
    for (size_t j = 0; j < animals.size(); ++j) {
      const float* v = af.data() + 21 * j;
      const std::int32_t* q = ai.data() + 7 * j;
      AnimalInView& a = animals[j];
      std::copy(v, v + 9, a.R_w_a);
      std::copy(v + 9, v + 12, a.c_w);
      std::copy(v + 12, v + 15, a.semi_axes_m);
      std::copy(v + 15, v + 18, a.tone_a);
      std::copy(v + 18, v + 21, a.tone_b);
      a.cls = q[0], a.id = q[1];
      if (a.cls < 0 || a.cls > 3) throw std::invalid_argument("animal class id must be 0..3");
      a.r0 = std::max(0, q[2]), a.r1 = std::min(H, q[3]), a.c0 = std::max(0, q[4]), a.c1 = std::min(W, q[5]);
      if (q[6] >= n_app || q[6] < -1)
        throw std::invalid_argument("animal " + std::to_string(a.id) + ": appearance index " + std::to_string(q[6]) +
                                    " outside the " + std::to_string(n_app) + " set by set_appearances");
      if (q[6] >= 0) {
        a.appearance = atlas_.data() + static_cast<long>(q[6]) * app_n * app_n * 6;
        a.appearance_n = app_n;
      }
    }
    F32 radiance({py::ssize_t(3), py::ssize_t(H), py::ssize_t(W)});
    F32 depth({py::ssize_t(H), py::ssize_t(W)});
    py::array_t<std::int32_t> instance({py::ssize_t(H), py::ssize_t(W)});
    RenderTargets out{radiance.mutable_data(), depth.mutable_data(), instance.mutable_data()};
    {
      py::gil_scoped_release nogil;
      impl_->render(s.rays, s.lights, s.bs, fs, animals, out);
    }
    return py::make_tuple(radiance, depth, instance);
  }

  float textureNoise(int cls, std::array<float, 3> p, float scale) const {
    return impl_->textureNoise(cls, p.data(), scale);
  }

 private:
  std::unique_ptr<Raycaster> impl_;
  std::vector<py::object> keep_;
  F32 atlas_;
  bool has_atlas_ = false;
  std::vector<CameraSlot> cams_;
};

}  // namespace

PYBIND11_MODULE(_native, m) {
  m.doc() = "hybrid_vio simulator kernels (ray caster, marine snow, motion blur, sensor); single-threaded per call";
  m.attr("T_MAX_M") = kTMaxM;

  py::class_<PyRaycaster>(m, "Raycaster")
      .def(py::init<py::handle, py::handle, py::handle, std::pair<float, float>, float, int, py::handle, float, float,
                    float, py::handle, py::handle, py::handle, py::handle, py::handle>(),
           py::arg("height"), py::arg("albedo0"), py::arg("albedo2"), py::arg("size_m"), py::arg("texel_m"),
           py::arg("newton_steps"), py::arg("wall"), py::arg("wall_texel_m"), py::arg("walls_height_m"),
           py::arg("surface_z_m"), py::arg("beta_per_m"), py::arg("veil_rgb"), py::arg("ambient_rgb"),
           py::arg("tex_freq"), py::arg("tex_phase"))
      .def("add_camera", &PyRaycaster::addCamera, py::arg("rays_c"), py::arg("ray_len"), py::arg("width"),
           py::arg("height"), py::arg("fx"), py::arg("lamps"), py::arg("lamp_rgb"), py::arg("intensity"),
           py::arg("cone_half_angle_rad"), py::arg("bs_table"), py::arg("d_min_m"), py::arg("d_max_m"),
           "Register a camera's rays, lamps and backscatter table; returns its index.")
      .def("render", &PyRaycaster::render, py::arg("camera"), py::arg("R_w_c"), py::arg("o_w"), py::arg("ambient_on"),
           py::arg("lamps_on"), py::arg("animals_f"), py::arg("animals_i"), py::arg("true_radiance") = false,
           "(radiance [3, H, W], depth [H, W] (inf = nothing hit), instance [H, W] int32 (-1 = none)); "
           "true_radiance: J as in clear water (no line-of-sight attenuation, veil or backscatter)")
      .def("set_appearances", &PyRaycaster::setAppearances, py::arg("appearances"),
           "Real instances' maps [n, N, N, 6] (albedo rgb, relief, dh/du, dh/dv), by animals_i column 7")
      .def("texture_noise", &PyRaycaster::textureNoise, py::arg("cls"), py::arg("p"), py::arg("scale") = 1.0f);

  m.def(
      "add_marine_snow",
      [](py::handle out, py::handle depth, py::handle p_cell, py::handle size_m, py::handle brightness, double cell_m,
         int width, int height, double fx, double fy, double cx, double cy, const std::string& model,
         const std::vector<double>& dist, py::handle T_w_c, std::array<double, 3> beta, std::array<double, 3> ambient,
         double intensity, double cone_half_angle_rad, py::handle lamps, double ambient_on, double lamps_on) {
        const CameraIntrinsics cam = cameraOf(width, height, fx, fy, cx, cy, model, dist);
        auto o = need<float>(out, "out", {3, height, width});
        auto d = need<float>(depth, "depth", {height, width});
        auto pc = need<double>(p_cell, "p_cell", {-1, 3});
        const py::ssize_t n = pc.shape(0);
        auto sz = need<double>(size_m, "size_m", {n});
        auto br = need<double>(brightness, "brightness", {n});
        auto T = need<double>(T_w_c, "T_w_c", {4, 4});
        auto lp = need<double>(lamps, "lamps", {-1, 6});
        SnowParticles p{pc.data(), sz.data(), br.data(), static_cast<int>(n), cell_m};
        SnowLight l;
        for (int k = 0; k < 3; ++k) l.beta_per_m[k] = beta[k], l.ambient_rgb[k] = ambient[k];
        l.intensity = intensity, l.cone_half_angle_rad = cone_half_angle_rad;
        l.lamps.assign(lp.data(), lp.data() + lp.size());
        l.ambient_on = ambient_on, l.lamps_on = lamps_on;
        py::gil_scoped_release nogil;
        return addMarineSnow(p, cam, T.data(), l, d.data(), o.mutable_data());
      },
      py::arg("out"), py::arg("depth"), py::arg("p_cell"), py::arg("size_m"), py::arg("brightness"), py::arg("cell_m"),
      py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("model"),
      py::arg("distortion"), py::arg("T_w_c"), py::arg("beta_per_m"), py::arg("ambient_rgb"), py::arg("intensity"),
      py::arg("cone_half_angle_rad"), py::arg("lamps"), py::arg("ambient_on"), py::arg("lamps_on"),
      "Adds marine snow to out [3, H, W] in place; returns the number of particles drawn.");

  m.def(
      "motion_blur",
      [](py::handle img, py::handle depth, py::handle rays_c, py::handle R_end_mid, std::array<float, 3> t_end_mid,
         int taps, int width, int height, double fx, double fy, double cx, double cy, const std::string& model,
         const std::vector<double>& dist) -> py::object {
        const CameraIntrinsics cam = cameraOf(width, height, fx, fy, cx, cy, model, dist);
        auto im = need<float>(img, "img", {3, height, width});
        auto d = need<float>(depth, "depth", {height, width});
        auto r = need<float>(rays_c, "rays_c", {py::ssize_t(width) * height, 3});
        auto R = need<float>(R_end_mid, "R_end_mid", {3, 3});
        if (taps < 1) throw std::invalid_argument("taps must be >= 1");
        ExposureMotion mo;
        mo.rays_c = r.data(), mo.depth_m = d.data();
        std::copy(R.data(), R.data() + 9, mo.R_end_mid);
        std::copy(t_end_mid.begin(), t_end_mid.end(), mo.t_end_mid);
        F32 out({py::ssize_t(3), py::ssize_t(height), py::ssize_t(width)});
        bool blurred;
        {
          py::gil_scoped_release nogil;
          blurred = motionBlur(cam, mo, taps, im.data(), out.mutable_data());
        }
        if (!blurred) return py::none();
        return std::move(out);
      },
      py::arg("img"), py::arg("depth"), py::arg("rays_c"), py::arg("R_end_mid"), py::arg("t_end_mid"), py::arg("taps"),
      py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"), py::arg("model"),
      py::arg("distortion"),
      "The image averaged along each pixel's motion over the exposure, or None where it moves under 0.35 px.");

  m.def(
      "expose",
      [](py::handle radiance, py::handle vignette, py::handle noise, float gain, float shot_noise, float read_noise,
         float gamma, bool colour) {
        auto rad = need<float>(radiance, "radiance", {3, -1, -1});
        const py::ssize_t H = rad.shape(1), W = rad.shape(2);
        auto vig = need<float>(vignette, "vignette", {H, W});
        auto nz = need<float>(noise, "noise", {colour ? 3 : 1, H, W});
        if (!(gamma > 0)) throw std::invalid_argument("gamma must be > 0");
        SensorParams p{gain, shot_noise, read_noise, gamma, colour};
        py::array_t<std::uint8_t> out =
            colour ? py::array_t<std::uint8_t>({H, W, py::ssize_t(3)}) : py::array_t<std::uint8_t>({H, W});
        {
          py::gil_scoped_release nogil;
          hvio::sim::expose(p, static_cast<int>(W), static_cast<int>(H), rad.data(), vig.data(), nz.data(),
                            out.mutable_data());
        }
        return out;
      },
      py::arg("radiance"), py::arg("vignette"), py::arg("noise"), py::arg("gain"), py::arg("shot_noise"),
      py::arg("read_noise"), py::arg("gamma"), py::arg("colour"),
      "uint8 BGR [H, W, 3] (colour) or grey [H, W] from linear radiance, with shot + read noise and gamma.");
}
