// GTSAM's numerical-Jacobian check for the factor tests. GTSAM 4.1's factorTesting.h defines its
// functions out of line, so it can be included in one translation unit only (factor_jacobians.cpp);
// each test_<factor>.cpp calls it through here.
#pragma once

#include <gtsam/nonlinear/NonlinearFactor.h>
#include <gtsam/nonlinear/Values.h>

#include <string>

namespace hvio::testing {

/// gtsam::internal::testFactorJacobians: the factor's Jacobians at `values` against central
/// differences with step `delta`, within `tolerance`.
bool factorJacobiansMatchNumerical(const std::string& name, const gtsam::NoiseModelFactor& factor,
                                   const gtsam::Values& values, double delta, double tolerance);

}  // namespace hvio::testing
