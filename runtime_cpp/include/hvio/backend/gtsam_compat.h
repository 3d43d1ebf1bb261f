// Header locations that moved between GTSAM 4.1 (our build) and 4.2/4.3 (a Jetson's own).
#pragma once

#if __has_include(<gtsam/nonlinear/IncrementalFixedLagSmoother.h>)
#include <gtsam/nonlinear/IncrementalFixedLagSmoother.h>
#else
#include <gtsam_unstable/nonlinear/IncrementalFixedLagSmoother.h>
#endif
