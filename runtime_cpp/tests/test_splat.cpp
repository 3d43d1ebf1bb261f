// splat/rasterizer: the hand-written backward against central differences of the forward on a
// small scene (every parameter kind), thread-count independence, and bad cameras refused.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "hvio/core/errors.h"
#include "hvio/splat/rasterizer.h"

namespace {

using hvio::splat::Camera;
using hvio::splat::Gaussians;

struct Scene {
  std::vector<double> means, log_scales, quats, opacity, colours;
  Gaussians view() const {
    Gaussians g;
    g.means = means.data(), g.log_scales = log_scales.data(), g.quats = quats.data();
    g.opacity_logits = opacity.data(), g.colours = colours.data(), g.n = static_cast<int>(opacity.size());
    return g;
  }
};

Scene randomScene(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Scene s;
  for (int i = 0; i < n; ++i) {
    s.means.insert(s.means.end(), {0.3 * u(rng), 0.3 * u(rng), 1.2 + 0.4 * u(rng)});
    for (int k = 0; k < 3; ++k) s.log_scales.push_back(std::log(0.06 + 0.04 * u(rng)));
    for (int k = 0; k < 4; ++k) s.quats.push_back(u(rng));
    s.opacity.push_back(u(rng));
    for (int k = 0; k < 3; ++k) s.colours.push_back(0.5 + 0.5 * u(rng));
  }
  return s;
}

Camera smallCamera() {
  Camera c;
  c.width = 36, c.height = 30, c.fx = 40, c.fy = 42, c.cx = 17.5, c.cy = 14.5;
  return c;
}

// L = sum_p w_p . C_p with fixed weights
double lossOf(const Scene& s, const Camera& cam, const std::vector<double>& w) {
  std::vector<double> img;
  hvio::splat::RenderState st;
  hvio::splat::render(s.view(), cam, {}, img, st);
  double L = 0;
  for (size_t k = 0; k < img.size(); ++k) L += w[k] * img[k];
  return L;
}

TEST(Splat, BackwardMatchesCentralDifferences) {
  const Scene s = randomScene(12, 3);
  const Camera cam = smallCamera();
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  std::vector<double> w(3 * cam.width * cam.height);
  for (auto& x : w) x = nd(rng);
  std::vector<double> img;
  hvio::splat::RenderState st;
  hvio::splat::render(s.view(), cam, {}, img, st);
  hvio::splat::GaussianGrads g;
  hvio::splat::renderBackward(s.view(), cam, {}, st, w.data(), g);
  // the thresholds (alpha >= 1/255, tiles) make L piecewise smooth: a small step stays inside
  const double h = 1e-6;
  auto check = [&](std::vector<double> Scene::*field, const std::vector<double>& analytic, const char* name) {
    for (size_t k = 0; k < analytic.size(); ++k) {
      Scene a = s, b = s;
      (a.*field)[k] += h, (b.*field)[k] -= h;
      const double numeric = (lossOf(a, cam, w) - lossOf(b, cam, w)) / (2 * h);
      EXPECT_NEAR(analytic[k], numeric, 1e-4 * (1 + std::abs(numeric))) << name << "[" << k << "]";
    }
  };
  check(&Scene::means, g.means, "means");
  check(&Scene::log_scales, g.log_scales, "log_scales");
  check(&Scene::quats, g.quats, "quats");
  check(&Scene::opacity, g.opacity_logits, "opacity_logits");
  check(&Scene::colours, g.colours, "colours");
}

TEST(Splat, ThreadCountDoesNotChangeTheImage) {
  const Scene s = randomScene(60, 7);
  const Camera cam = smallCamera();
  std::vector<double> a, b;
  hvio::splat::RenderState sa, sb;
  hvio::splat::RenderOptions one, three;
  one.threads = 1, three.threads = 3;
  hvio::splat::render(s.view(), cam, one, a, sa);
  hvio::splat::render(s.view(), cam, three, b, sb);
  EXPECT_EQ(a, b);
}

TEST(Splat, BadCameraIsRefused) {
  const Scene s = randomScene(3, 1);
  Camera cam = smallCamera();
  cam.fx = 0;
  std::vector<double> img;
  hvio::splat::RenderState st;
  EXPECT_THROW(hvio::splat::render(s.view(), cam, {}, img, st), hvio::InputError);
}

}  // namespace
