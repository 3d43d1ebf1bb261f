// Binary descriptors at the front-end's tracked features, for the estimator's local map
// (estimator.map_reuse, docs/estimator.md): a landmark that left the fixed-lag window is
// re-found by the descriptor of the feature that sees it again.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "hvio/core/features.h"

namespace hvio::frontend {

/// ORB's rBRIEF (256 bits, 31-px patch, one pyramid level) at each feature's left pixel uv0,
/// oriented by the patch's intensity centroid as ORB orients its corners, so a landmark seen
/// from another heading (an overlapping lane flown the other way) keeps its descriptor.
/// Sets has_descriptor / descriptor; features within the patch radius of the border get none.
/// `grey`: the left image, CV_8U.
void describeFeatures(const cv::Mat& grey, std::vector<FeatureObs>* obs);

}  // namespace hvio::frontend
