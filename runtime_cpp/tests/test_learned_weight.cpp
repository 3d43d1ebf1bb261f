// The learned reliability weight (method.md M3, issue 18) as the pipeline runs it:
// frontend::LearnedWeight on the exported reliability_net gives torch's weights to 1e-5 (the
// fixtures of `python -m export.fixtures`, see test_onnx_parity.cpp), sets every observation's
// weight in one batch, and refuses a model whose contract is not the runtime's evidence.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hvio/core/errors.h"
#include "hvio/frontend/reliability_weight.h"

using hvio::frontend::LearnedWeight;

namespace {

const std::string kDir = HVIO_TEST_FIXTURES_DIR;

std::vector<float> readFloats(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("missing fixture " + path + " (run: make test-fixtures)");
  std::vector<float> v(static_cast<std::size_t>(in.tellg()) / sizeof(float));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
  return v;
}

}  // namespace

TEST(LearnedWeight, MatchesTorchOnTheSameEvidence) {
  LearnedWeight w(kDir + "/reliability_net.onnx", {});
  const auto x = readFloats(kDir + "/input.f32");
  const auto torch_w = readFloats(kDir + "/torch.f32");
  const auto cpp_w = w.weights(x);
  ASSERT_EQ(cpp_w.size(), torch_w.size());
  for (std::size_t i = 0; i < cpp_w.size(); ++i) EXPECT_NEAR(cpp_w[i], torch_w[i], 1e-5) << "row " << i;
}

TEST(LearnedWeight, SetsEveryObservationInOneBatch) {
  LearnedWeight w(kDir + "/reliability_net.onnx", {});
  const auto x = readFloats(kDir + "/input.f32");
  const auto torch_w = readFloats(kDir + "/torch.f32");
  std::vector<hvio::FeatureObs> obs(3);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    auto& e = obs[i].evidence;
    const float* r = &x[i * hvio::FeatureEvidence::kSize];
    e = {r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]};
  }
  w.apply(&obs);
  for (std::size_t i = 0; i < obs.size(); ++i) EXPECT_NEAR(obs[i].weight, torch_w[i], 1e-5);
  std::vector<hvio::FeatureObs> none;
  w.apply(&none);  // a frame without features: no call, no error
}

TEST(LearnedWeight, AShareBelowOneMixesTheHandMadeWeightInLogs) {
  LearnedWeight w(kDir + "/reliability_net.onnx", {});
  const auto x = readFloats(kDir + "/input.f32");
  const auto torch_w = readFloats(kDir + "/torch.f32");
  std::vector<hvio::FeatureObs> obs(3);
  const float handmade[3] = {0.05f, 0.3f, 1.0f};
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const float* r = &x[i * hvio::FeatureEvidence::kSize];
    obs[i].evidence = {r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]};
    obs[i].weight = handmade[i];
  }
  auto zero = obs;
  w.apply(&obs, 0.25);
  w.apply(&zero, 0.0);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    EXPECT_NEAR(obs[i].weight, std::pow(handmade[i], 0.75) * std::pow(torch_w[i], 0.25), 1e-5) << "row " << i;
    EXPECT_FLOAT_EQ(zero[i].weight, handmade[i]);  // share 0: the hand-made weight unchanged
  }
}

TEST(LearnedWeight, DefaultModelPathIsTheRepositorysUnlessConfigured) {
  EXPECT_EQ(hvio::frontend::reliabilityModelPath("/x/m.onnx"), "/x/m.onnx");
  EXPECT_NE(hvio::frontend::reliabilityModelPath("").find("reliability.onnx"), std::string::npos);
}

TEST(LearnedWeight, AModelWithoutContractIsRefused) {
  try {
    LearnedWeight w(kDir + "/no_contract.onnx", {});
    FAIL() << "expected ModelError";
  } catch (const hvio::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("hvio.contract"), std::string::npos) << e.what();
  }
}
