// Foundation acceptance 3: the C++ runtime (ONNX Runtime through OnnxModel) gives the same
// outputs as torch and as onnxruntime-Python on the same input. The fixtures are written by
// `python -m export.fixtures` (make test runs it first): model.onnx, input.f32, torch.f32,
// ort_python.f32 and shapes.json.
// Tolerance: 1e-5 absolute + 1e-5 relative (float32 kernels may fuse differently).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "hvio/core/errors.h"
#include "hvio/inference/onnx_model.h"

using hvio::inference::OnnxModel;
using hvio::inference::Tensor;

namespace {

const std::string kDir = HVIO_TEST_FIXTURES_DIR;

std::vector<float> readFloats(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("missing fixture " + path + " (run: make test-fixtures)");
  const auto bytes = static_cast<std::size_t>(in.tellg());
  std::vector<float> v(bytes / sizeof(float));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(bytes));
  return v;
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("missing fixture " + path + " (run: make test-fixtures)");
  return nlohmann::json::parse(in);
}

void expectClose(const std::vector<float>& a, const std::vector<float>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i], b[i], 1e-5 + 1e-5 * std::abs(b[i])) << what << " at " << i;
  }
}

}  // namespace

TEST(OnnxParity, ReliabilityNetMatchesTorchAndOnnxRuntimePython) {
  const auto shapes = readJson(kDir + "/shapes.json");
  OnnxModel model(kDir + "/reliability_net.onnx", "reliability_net");
  EXPECT_EQ(model.contract().model_kind, "reliability_net");
  Tensor in;
  in.shape = shapes["input"].get<std::vector<std::int64_t>>();
  in.data = readFloats(kDir + "/input.f32");
  ASSERT_EQ(in.data.size(), in.numel());
  const auto out = model.run({in});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].shape, shapes["output"].get<std::vector<std::int64_t>>());
  expectClose(out[0].data, readFloats(kDir + "/torch.f32"), "vs torch");
  expectClose(out[0].data, readFloats(kDir + "/ort_python.f32"), "vs onnxruntime-Python");
}

TEST(OnnxParity, WrongInputShapeIsAnInputError) {
  OnnxModel model(kDir + "/reliability_net.onnx", "reliability_net");
  Tensor in;
  in.shape = {2, 3};
  in.data.assign(6, 0.f);
  try {
    model.run({in});
    FAIL() << "expected InputError";
  } catch (const hvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[2, 3]"), std::string::npos) << e.what();
  }
}

TEST(OnnxContract, CorruptFileIsRefusedWithItsPath) {
  const std::string path = kDir + "/corrupt.onnx";
  std::ofstream(path, std::ios::binary) << "this is not a protobuf";
  try {
    OnnxModel model(path, "reliability_net");
    FAIL() << "expected ModelError";
  } catch (const hvio::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.onnx"), std::string::npos) << e.what();
  }
}

TEST(OnnxContract, ModelOfAnotherKindIsRefused) {
  try {
    OnnxModel model(kDir + "/reliability_net.onnx", "detector");
    FAIL() << "expected ModelError";
  } catch (const hvio::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("model_kind"), std::string::npos) << e.what();
  }
}

TEST(OnnxContract, MissingContractMetadataIsRefused) {
  try {
    OnnxModel model(kDir + "/no_contract.onnx", "");
    FAIL() << "expected ModelError";
  } catch (const hvio::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("hvio.contract"), std::string::npos) << e.what();
  }
}

TEST(OnnxContract, ParserNamesTheBrokenField) {
  const std::string ok_io = R"("inputs":[{"name":"x","shape":[-1,4]}],"outputs":[{"name":"y","shape":[-1,1]}])";
  auto expectField = [](const std::string& json, const std::string& field) {
    try {
      hvio::inference::parseContract(json, "m.onnx");
      FAIL() << "expected ModelError for " << json;
    } catch (const hvio::ModelError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expectField("{not json", "not valid JSON");
  expectField(R"({"model_kind":"d","model_version":"1",)" + ok_io + "}", "contract_version");
  expectField(R"({"contract_version":9,"model_kind":"d","model_version":"1",)" + ok_io + "}", "contract_version");
  expectField(R"({"contract_version":1,"model_version":"1",)" + ok_io + "}", "model_kind");
  expectField(R"({"contract_version":1,"model_kind":"d","model_version":"1","outputs":[]})", "inputs");
  expectField(
      R"({"contract_version":1,"model_kind":"d","model_version":"1","inputs":[{"name":"x"}],"outputs":[{"name":"y","shape":[1]}]})",
      "inputs[0].shape");
  const auto c = hvio::inference::parseContract(
      R"({"contract_version":1,"model_kind":"d","model_version":"1",)" + ok_io + "}", "m.onnx");
  EXPECT_EQ(c.inputs[0].shape, (std::vector<std::int64_t>{-1, 4}));
}
