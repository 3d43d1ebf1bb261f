// The species detector of the runtime (hvio/perception/detector.h): decoding and NMS on a
// hand-made raw output, letterbox geometry, the shipped model end to end, and refusal of
// corrupt or mismatched models (issue 8, acceptance 4).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>

#include "hvio/core/errors.h"
#include "hvio/perception/detector.h"

using hvio::perception::Detector;
using hvio::perception::DetectorOptions;

namespace {

const std::string kModel = std::string(HVIO_SOURCE_DIR) + "/../models/detector/uodd_detector.onnx";

// The model is shipped in the repository: its absence is a failure, not a reason to skip.
bool shippedModelPresent() { return std::ifstream(kModel).good(); }

}  // namespace

TEST(Detector, LoadsShippedModelWithItsContract) {
  ASSERT_TRUE(shippedModelPresent()) << "shipped model " << kModel << " absent";
  Detector d(kModel);
  const auto& c = d.contract();
  EXPECT_EQ(c.class_names, (std::vector<std::string>{"sea_cucumber", "sea_urchin", "scallop"}));
  EXPECT_EQ(c.strides, (std::vector<int>{8, 16, 32}));
  EXPECT_EQ(c.num_points, (c.input_width / 8) * (c.input_height / 8) + (c.input_width / 16) * (c.input_height / 16) +
                              (c.input_width / 32) * (c.input_height / 32));
}

TEST(Detector, DecodeMapsBoxesBackAndSuppressesPerClass) {
  ASSERT_TRUE(shippedModelPresent()) << "shipped model " << kModel << " absent";
  DetectorOptions o;
  o.score_threshold = 0.3f;
  Detector d(kModel, o);
  const auto& c = d.contract();
  const int cols = 5 + static_cast<int>(c.class_names.size());
  hvio::inference::Tensor raw;
  raw.shape = {1, c.num_points, cols};
  raw.data.assign(static_cast<std::size_t>(c.num_points) * cols, -20.f);  // every score ~0
  const int w8 = c.input_width / 8;
  auto set = [&](int x, int y, std::array<float, 4> ltrb, int cls, float logit) {
    float* p = raw.data.data() + static_cast<std::size_t>(y * w8 + x) * cols;
    for (int k = 0; k < 4; ++k) p[k] = ltrb[k];
    p[4] = 5.f;
    p[5 + cls] = logit;
  };
  set(2, 1, {10, 6, 10, 6}, 1, 5.f);  // point (20, 12): box (10, 6, 30, 18) in input px
  set(3, 1, {18, 6, 2, 6}, 1, 3.f);   // point (28, 12): the same box, lower score -> suppressed
  set(4, 1, {26, 6, -6, 6}, 2, 4.f);  // point (36, 12): the same box, other class -> kept
  const auto dets = d.decode(raw, 0.5, 400, 300, 123);
  ASSERT_EQ(dets.size(), 2u);
  EXPECT_EQ(dets[0].class_id, 1);
  EXPECT_EQ(dets[0].class_name, "sea_urchin");
  EXPECT_EQ(dets[0].t_ns, 123);
  const double s5 = 1.0 / (1.0 + std::exp(-5.0));
  EXPECT_NEAR(dets[0].score, s5, 1e-6);
  EXPECT_NEAR(dets[0].box_px[0], 20.f, 1e-4);
  EXPECT_NEAR(dets[0].box_px[1], 12.f, 1e-4);
  EXPECT_NEAR(dets[0].box_px[2], 60.f, 1e-4);
  EXPECT_NEAR(dets[0].box_px[3], 36.f, 1e-4);
  EXPECT_EQ(dets[1].class_id, 2);
  EXPECT_NEAR(dets[1].score, std::sqrt(s5 / (1.0 + std::exp(-4.0))), 1e-6);
}

TEST(Detector, LetterboxKeepsAspectAndPadsGrey) {
  ASSERT_TRUE(shippedModelPresent()) << "shipped model " << kModel << " absent";
  Detector d(kModel);
  const auto& c = d.contract();
  cv::Mat img(c.input_height, c.input_width * 2, CV_8UC3, cv::Scalar(0, 0, 255));  // pure red (BGR)
  const auto p = d.preprocess(img);
  EXPECT_NEAR(p.scale, 0.5, 1e-12);
  const std::size_t plane = static_cast<std::size_t>(c.input_width) * c.input_height;
  EXPECT_NEAR(p.tensor.data[0], 1.0f, 1e-6);      // R plane, top-left: image
  EXPECT_NEAR(p.tensor.data[plane], 0.0f, 1e-6);  // G plane
  const std::size_t bottom = plane - 1;           // bottom-right: padding
  EXPECT_NEAR(p.tensor.data[bottom], 114.f / 255.f, 1e-6);
  EXPECT_THROW(d.preprocess(cv::Mat(10, 10, CV_8UC1)), hvio::InputError);
}

TEST(Detector, RefusesCorruptFile) {
  const std::string path = ::testing::TempDir() + "corrupt_detector.onnx";
  {
    std::ofstream out(path, std::ios::binary);
    out << "this is not a protobuf \x01\x02\x03";
  }
  try {
    Detector d(path);
    FAIL() << "a corrupt file was accepted";
  } catch (const hvio::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot load"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}
