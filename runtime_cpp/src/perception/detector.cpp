#include "hvio/perception/detector.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/core/errors.h"

namespace hvio::perception {
namespace {

std::string fieldError(const std::string& path, const std::string& field, const std::string& what) {
  return path + ": contract field '" + field + "' " + what;
}

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

}  // namespace

DetectorContract parseDetectorContract(const inference::ModelContract& c, const std::string& path) {
  DetectorContract d;
  if (c.inputs.size() != 1) throw ModelError(fieldError(path, "inputs", "must list one tensor (the image)"));
  if (c.outputs.size() != 1)
    throw ModelError(fieldError(path, "outputs", "must list one tensor (the raw predictions)"));
  const auto& in = c.inputs[0].shape;
  if (in.size() != 4 || in[1] != 3 || in[2] <= 0 || in[3] <= 0 || in[2] % 32 || in[3] % 32) {
    throw ModelError(fieldError(path, "inputs[0].shape", "must be [1, 3, H, W] with fixed H, W multiples of 32"));
  }
  d.input_height = static_cast<int>(in[2]);
  d.input_width = static_cast<int>(in[3]);
  if (c.class_names.empty()) throw ModelError(fieldError(path, "class_names", "is missing or empty"));
  d.class_names = c.class_names;
  if (c.input_mean.size() != 3 || c.input_std.size() != 3) {
    throw ModelError(fieldError(path, "normalisation", "must give 3 means and 3 stds (RGB)"));
  }
  for (int k = 0; k < 3; ++k) {
    d.mean[k] = c.input_mean[k];
    d.std[k] = c.input_std[k];
  }
  nlohmann::json root = nlohmann::json::parse(c.raw_json);
  if (!root.contains("extra") || !root["extra"].is_object()) throw ModelError(fieldError(path, "extra", "is missing"));
  const auto& extra = root["extra"];
  if (!extra.contains("strides") || !extra["strides"].is_array() || extra["strides"].empty()) {
    throw ModelError(fieldError(path, "extra.strides", "is missing or empty"));
  }
  for (const auto& s : extra["strides"]) {
    if (!s.is_number_integer() || s.get<int>() <= 0 || d.input_width % s.get<int>() || d.input_height % s.get<int>()) {
      throw ModelError(
          fieldError(path, "extra.strides", "has " + s.dump() + ", not a positive divisor of the input size"));
    }
    d.strides.push_back(s.get<int>());
    d.num_points += static_cast<std::int64_t>(d.input_width / d.strides.back()) * (d.input_height / d.strides.back());
  }
  if (extra.contains("input_scale")) {
    if (!extra["input_scale"].is_number() || !(extra["input_scale"].get<double>() > 0)) {
      throw ModelError(fieldError(path, "extra.input_scale", "must be a positive number"));
    }
    d.input_scale = extra["input_scale"].get<float>();
  }
  if (extra.contains("pad_value")) {
    if (!extra["pad_value"].is_number_integer())
      throw ModelError(fieldError(path, "extra.pad_value", "must be an integer"));
    d.pad_value = extra["pad_value"].get<int>();
  }
  if (extra.value("layout", "") != "ltrb_px,centerness_logit,class_logits") {
    throw ModelError(fieldError(path, "extra.layout",
                                "is '" + extra.value("layout", std::string("(missing)")) +
                                    "', expected 'ltrb_px,centerness_logit,class_logits'"));
  }
  const auto& out = c.outputs[0].shape;
  const auto cols = static_cast<std::int64_t>(5 + d.class_names.size());
  if (out.size() != 3) throw ModelError(fieldError(path, "outputs[0].shape", "must be [1, N, 5 + classes]"));
  if (out[2] != cols) {
    throw ModelError(fieldError(path, "class_names",
                                "lists " + std::to_string(d.class_names.size()) +
                                    " classes, but outputs[0].shape has " + std::to_string(out[2]) +
                                    " columns (5 + classes = " + std::to_string(cols) + ")"));
  }
  if (out[1] != d.num_points) {
    throw ModelError(fieldError(path, "outputs[0].shape",
                                "has " + std::to_string(out[1]) + " rows, the input size and " + "extra.strides give " +
                                    std::to_string(d.num_points)));
  }
  return d;
}

Detector::Detector(const std::string& model_path, const DetectorOptions& options) : options_(options) {
  model_ = std::make_unique<inference::OnnxModel>(model_path, "detector", options.runtime);
  contract_ = parseDetectorContract(model_->contract(), model_path);
  point_xy_.reserve(static_cast<std::size_t>(contract_.num_points) * 2);
  for (int s : contract_.strides) {
    for (int y = 0; y < contract_.input_height / s; ++y) {
      for (int x = 0; x < contract_.input_width / s; ++x) {
        point_xy_.push_back(static_cast<float>(x * s + s / 2.0));
        point_xy_.push_back(static_cast<float>(y * s + s / 2.0));
      }
    }
  }
}

Preprocessed Detector::preprocess(const cv::Mat& image_bgr) const {
  if (image_bgr.empty() || image_bgr.type() != CV_8UC3) {
    throw InputError("detector input: expected an 8-bit 3-channel BGR image, got type " +
                     std::to_string(image_bgr.type()) + " size " + std::to_string(image_bgr.cols) + "x" +
                     std::to_string(image_bgr.rows));
  }
  const int W = contract_.input_width, H = contract_.input_height;
  const int w = image_bgr.cols, h = image_bgr.rows;
  const double s = std::min(static_cast<double>(W) / w, static_cast<double>(H) / h);
  const int nw = std::max(1, static_cast<int>(std::lround(w * s)));
  const int nh = std::max(1, static_cast<int>(std::lround(h * s)));
  cv::Mat resized;
  cv::resize(image_bgr, resized, cv::Size(nw, nh), 0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  Preprocessed p;
  p.scale = s;
  p.image_width = w;
  p.image_height = h;
  p.tensor.shape = {1, 3, H, W};
  p.tensor.data.assign(static_cast<std::size_t>(3) * H * W, 0.f);
  float lut[3][256];  // uint8 -> normalised float, per channel (RGB)
  for (int c = 0; c < 3; ++c) {
    for (int v = 0; v < 256; ++v) lut[c][v] = (v * contract_.input_scale - contract_.mean[c]) / contract_.std[c];
  }
  const std::size_t plane = static_cast<std::size_t>(H) * W;
  for (int c = 0; c < 3; ++c) {
    std::fill(p.tensor.data.begin() + c * plane, p.tensor.data.begin() + (c + 1) * plane, lut[c][contract_.pad_value]);
  }
  for (int y = 0; y < nh; ++y) {
    const auto* row = resized.ptr<cv::Vec3b>(y);
    for (int x = 0; x < nw; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      p.tensor.data[i] = lut[0][row[x][2]];  // BGR -> RGB planes
      p.tensor.data[plane + i] = lut[1][row[x][1]];
      p.tensor.data[2 * plane + i] = lut[2][row[x][0]];
    }
  }
  return p;
}

inference::Tensor Detector::infer(const inference::Tensor& input) const {
  auto out = model_->run({input});
  return std::move(out.at(0));
}

std::vector<Detection> Detector::decode(const inference::Tensor& raw, double scale, int image_width, int image_height,
                                        std::int64_t t_ns) const {
  const std::int64_t n = contract_.num_points;
  const int nc = static_cast<int>(contract_.class_names.size());
  const int cols = 5 + nc;
  if (raw.shape.size() != 3 || raw.shape[1] != n || raw.shape[2] != cols) {
    throw InputError("detector decode: raw output has the wrong shape for this contract");
  }
  struct Cand {
    std::int64_t row;
    int cls;
    double score;
    std::array<double, 4> box;
  };
  // Candidates in row-major then class order; stable sorts keep that order for equal scores
  // (the numpy twin does the same, so both pick the same boxes).
  std::vector<Cand> cands;
  for (std::int64_t r = 0; r < n; ++r) {
    const float* p = raw.data.data() + r * cols;
    const double ctr = sigmoid(p[4]);
    for (int c = 0; c < nc; ++c) {
      const double score = std::sqrt(sigmoid(p[5 + c]) * ctr);
      if (score > options_.score_threshold) cands.push_back({r, c, score, {}});
    }
  }
  auto by_score = [](const Cand& a, const Cand& b) { return a.score > b.score; };
  if (static_cast<int>(cands.size()) > options_.pre_nms_top_k) {
    std::stable_sort(cands.begin(), cands.end(), by_score);
    cands.resize(options_.pre_nms_top_k);
  }
  for (auto& c : cands) {
    const float* p = raw.data.data() + c.row * cols;
    const double px = point_xy_[2 * c.row], py = point_xy_[2 * c.row + 1];
    c.box = {std::clamp((px - p[0]) / scale, 0.0, static_cast<double>(image_width)),
             std::clamp((py - p[1]) / scale, 0.0, static_cast<double>(image_height)),
             std::clamp((px + p[2]) / scale, 0.0, static_cast<double>(image_width)),
             std::clamp((py + p[3]) / scale, 0.0, static_cast<double>(image_height))};
  }
  auto iou = [](const std::array<double, 4>& a, const std::array<double, 4>& b) {
    const double iw = std::max(0.0, std::min(a[2], b[2]) - std::max(a[0], b[0]));
    const double ih = std::max(0.0, std::min(a[3], b[3]) - std::max(a[1], b[1]));
    const double inter = iw * ih;
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter + 1e-9);
  };
  std::vector<Cand> kept;
  for (int c = 0; c < nc; ++c) {
    std::vector<Cand> cls;
    for (const auto& k : cands)
      if (k.cls == c) cls.push_back(k);
    std::stable_sort(cls.begin(), cls.end(), by_score);
    std::vector<bool> removed(cls.size(), false);
    for (std::size_t i = 0; i < cls.size(); ++i) {
      if (removed[i]) continue;
      kept.push_back(cls[i]);
      for (std::size_t j = i + 1; j < cls.size(); ++j) {
        if (!removed[j] && iou(cls[i].box, cls[j].box) > options_.iou_threshold) removed[j] = true;
      }
    }
  }
  std::stable_sort(kept.begin(), kept.end(), by_score);
  if (static_cast<int>(kept.size()) > options_.max_detections) kept.resize(options_.max_detections);
  std::vector<Detection> dets;
  dets.reserve(kept.size());
  for (const auto& k : kept) {
    Detection d;
    d.t_ns = t_ns;
    d.class_id = k.cls;
    d.class_name = contract_.class_names[k.cls];
    d.score = static_cast<float>(k.score);
    for (int i = 0; i < 4; ++i) d.box_px[i] = static_cast<float>(k.box[i]);
    dets.push_back(std::move(d));
  }
  return dets;
}

std::vector<Detection> Detector::detect(const cv::Mat& image_bgr, std::int64_t t_ns) const {
  const Preprocessed p = preprocess(image_bgr);
  return decode(infer(p.tensor), p.scale, p.image_width, p.image_height, t_ns);
}

std::vector<Detection> Detector::detectFile(const std::string& path, std::int64_t t_ns) const {
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw InputError(path + ": image not readable (OpenCV imread)");
  return detect(image, t_ns);
}

}  // namespace hvio::perception
