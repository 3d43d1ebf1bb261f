// DepthFactor (backend/depth_factor.h): its residual and Jacobians (pose and surface height)
// against numerical differentiation, and the surface as a variable: a frozen first reading
// keeps that reading's noise as a bias, the variable averages it away.
#include <gtest/gtest.h>
#include <gtsam/inference/Symbol.h>
#include <gtsam/nonlinear/LevenbergMarquardtOptimizer.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/slam/BetweenFactor.h>
#include <gtsam/slam/PriorFactor.h>
#include "factor_jacobians.h"

#include <random>

#include "hvio/backend/depth_factor.h"

using gtsam::symbol_shorthand::X;
using gtsam::symbol_shorthand::Z;

TEST(DepthFactor, JacobiansMatchNumerical) {
  const gtsam::Point3 lever_b(0.1, -0.2, 0.3);
  hvio::backend::DepthFactor f(X(0), Z(0), 3.2, lever_b, gtsam::noiseModel::Isotropic::Sigma(1, 0.02));
  gtsam::Values v;
  v.insert(X(0), gtsam::Pose3(gtsam::Rot3::RzRyRx(0.3, -0.2, 0.7), gtsam::Point3(1, 2, -3)));
  v.insert(Z(0), 0.5);
  EXPECT_TRUE(hvio::testing::factorJacobiansMatchNumerical("DepthFactor", f, v, 1e-6, 1e-7));
  // The residual itself: surface at z = 0.5, sensor at z_w, measured depth 3.2.
  const double z_w = v.at<gtsam::Pose3>(X(0)).transformFrom(lever_b).z();
  EXPECT_NEAR(f.unwhitenedError(v)(0), (0.5 - z_w) - 3.2, 1e-12);
  // A surface 1 cm higher reads 1 cm more depth at the same pose.
  v.update(Z(0), 0.51);
  EXPECT_NEAR(f.unwhitenedError(v)(0), (0.51 - z_w) - 3.2, 1e-12);
}

// Poses at known heights (pinned), one reading each with 6 mm of noise, surface 5 m up. With the
// surface frozen at the first reading its error is that one sample's; as a variable with that
// reading as its prior, all readings average it (error ~ 6 mm / sqrt(n)).
TEST(DepthFactor, SurfaceVariableAveragesTheFirstReadingsNoise) {
  const double sigma_m = 0.006, surface_z = 5.0;
  const int n = 100;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, sigma_m);
  double frozen_err_sum = 0, variable_err_sum = 0;
  const int trials = 20;
  for (int trial = 0; trial < trials; ++trial) {
    gtsam::NonlinearFactorGraph graph;
    gtsam::Values values;
    double first_reading_surface = 0;
    for (int k = 0; k < n; ++k) {
      const gtsam::Pose3 T(gtsam::Rot3(), gtsam::Point3(0.1 * k, 0, -0.02 * k));
      const double depth = surface_z - T.z() + noise(rng);
      values.insert(X(k), T);
      graph.addPrior(X(k), T, gtsam::noiseModel::Isotropic::Sigma(6, 1e-6));
      if (k == 0) {
        first_reading_surface = T.z() + depth;
        graph.addPrior(Z(0), first_reading_surface, gtsam::noiseModel::Isotropic::Sigma(1, sigma_m));
        continue;  // the prior is this reading
      }
      graph.emplace_shared<hvio::backend::DepthFactor>(X(k), Z(0), depth, gtsam::Point3(0, 0, 0),
                                                       gtsam::noiseModel::Isotropic::Sigma(1, sigma_m));
    }
    values.insert(Z(0), first_reading_surface);
    const gtsam::Values result = gtsam::LevenbergMarquardtOptimizer(graph, values).optimize();
    frozen_err_sum += std::abs(first_reading_surface - surface_z);
    variable_err_sum += std::abs(result.at<double>(Z(0)) - surface_z);
  }
  const double frozen_err = frozen_err_sum / trials, variable_err = variable_err_sum / trials;
  EXPECT_GT(frozen_err, 0.003);               // ~ 0.8 sigma, the mean |error| of one reading
  EXPECT_LT(variable_err, 0.2 * frozen_err);  // ~ 1/sqrt(100) of it
}

TEST(DepthFactor, SurfaceRandomWalkFollowsADrift) {
  // The surface rises by 2 cm over 50 keyframes (the weather): linked by a random walk the
  // variables follow it; one frozen value could not.
  const double sigma_m = 0.006;
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, sigma_m);
  gtsam::NonlinearFactorGraph graph;
  gtsam::Values values;
  const int n = 50;
  for (int k = 0; k < n; ++k) {
    const double surface = 5.0 + 0.02 * k / (n - 1);
    const gtsam::Pose3 T(gtsam::Rot3(), gtsam::Point3(0, 0, -1.0));
    values.insert(X(k), T);
    values.insert(Z(k), 5.0);
    graph.addPrior(X(k), T, gtsam::noiseModel::Isotropic::Sigma(6, 1e-6));
    graph.emplace_shared<hvio::backend::DepthFactor>(X(k), Z(k), surface - T.z() + noise(rng), gtsam::Point3(0, 0, 0),
                                                     gtsam::noiseModel::Isotropic::Sigma(1, sigma_m));
    if (k == 0) graph.addPrior(Z(0), 5.0, gtsam::noiseModel::Isotropic::Sigma(1, sigma_m));
    if (k > 0)
      graph.emplace_shared<gtsam::BetweenFactor<double>>(Z(k - 1), Z(k), 0.0,
                                                         gtsam::noiseModel::Isotropic::Sigma(1, 0.002));
  }
  const gtsam::Values result = gtsam::LevenbergMarquardtOptimizer(graph, values).optimize();
  EXPECT_NEAR(result.at<double>(Z(n - 1)), 5.02, 0.006);
  EXPECT_NEAR(result.at<double>(Z(0)), 5.0, 0.006);
}
