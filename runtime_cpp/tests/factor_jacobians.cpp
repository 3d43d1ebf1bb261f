#include "factor_jacobians.h"

#include <gtsam/nonlinear/factorTesting.h>

namespace hvio::testing {

bool factorJacobiansMatchNumerical(const std::string& name, const gtsam::NoiseModelFactor& factor,
                                   const gtsam::Values& values, double delta, double tolerance) {
  return gtsam::internal::testFactorJacobians(name, factor, values, delta, tolerance);
}

}  // namespace hvio::testing
