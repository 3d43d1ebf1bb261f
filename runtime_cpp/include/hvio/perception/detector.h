// The species detector at run time: an ONNX model of kind "detector" (export/detector.py)
// behind hvio::inference::OnnxModel, with the pre-processing (letterbox, normalisation) and
// the decoding (points, scores, class-wise NMS) done here, as the contract states them.
// Its Python twin is detection_training/{data.py: letterbox, decode.py: decode}.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/inference/onnx_model.h"

namespace hvio::perception {

/// One detection; box in the ORIGINAL image's pixels (x0, y0, x1, y1), x right, y down.
struct Detection {
  std::int64_t t_ns = 0;
  int class_id = 0;
  std::string class_name;
  float score = 0.f;
  std::array<float, 4> box_px{};
};

struct DetectorOptions {
  float score_threshold = 0.3f;           ///< sqrt(p_class * p_centreness) above which a point counts
  float iou_threshold = 0.6f;             ///< class-wise NMS
  int pre_nms_top_k = 1000;               ///< best candidates kept before NMS
  int max_detections = 100;               ///< best detections kept after NMS
  inference::OnnxRuntimeOptions runtime;  ///< intra_op_threads = 1 by default
};

/// The facts of the detector contract (export/CONTRACT.md, "detector").
struct DetectorContract {
  int input_width = 0, input_height = 0;
  std::vector<int> strides;  ///< extra.strides, output rows level by level
  std::vector<std::string> class_names;
  std::array<float, 3> mean{}, std{};  ///< applied after scaling by input_scale
  float input_scale = 1.f / 255.f;     ///< extra.input_scale: uint8 -> float
  int pad_value = 114;                 ///< extra.pad_value: letterbox border grey
  std::int64_t num_points = 0;         ///< rows of the output
};

/// Letterbox result: a [1, 3, H, W] float tensor (RGB, normalised) and the scale applied.
struct Preprocessed {
  inference::Tensor tensor;
  double scale = 1.0;
  int image_width = 0, image_height = 0;
};

class Detector {
 public:
  /// Loads and checks the model: throws ModelError naming the broken contract field.
  explicit Detector(const std::string& model_path, const DetectorOptions& options = {});

  /// Detections of an 8-bit BGR image (OpenCV order), best first.
  std::vector<Detection> detect(const cv::Mat& image_bgr, std::int64_t t_ns = 0) const;
  /// Reads an image file (OpenCV) and detects; InputError when it cannot be read.
  std::vector<Detection> detectFile(const std::string& path, std::int64_t t_ns = 0) const;

  // The steps, exposed for the parity tests.
  Preprocessed preprocess(const cv::Mat& image_bgr) const;
  inference::Tensor infer(const inference::Tensor& input) const;
  std::vector<Detection> decode(const inference::Tensor& raw, double scale, int image_width, int image_height,
                                std::int64_t t_ns = 0) const;

  const DetectorContract& contract() const { return contract_; }
  const DetectorOptions& options() const { return options_; }
  const inference::OnnxModel& model() const { return *model_; }

 private:
  std::unique_ptr<inference::OnnxModel> model_;
  DetectorContract contract_;
  DetectorOptions options_;
  std::vector<float> point_xy_;  ///< [num_points * 2] point centres in input pixels
};

/// Checks the detector facts of a parsed contract against each other; throws ModelError
/// naming the field. Exposed for tests.
DetectorContract parseDetectorContract(const inference::ModelContract& c, const std::string& model_path);

}  // namespace hvio::perception
