// Front-end options (strict YAML), the EuRoC sensor.yaml reader and the ASL image list reader.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hvio/core/errors.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/io/asl_image_reader.h"
#include "hvio/io/euroc_calibration.h"

namespace fs = std::filesystem;
using namespace hvio;

namespace {

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("hvio_test_frontend_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

const char* kSensorYaml = R"(%YAML:1.0
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";

}  // namespace

TEST(FrontendOptionsYaml, DefaultFileEqualsBuiltInDefaults) {
  const auto o = frontend::FrontendOptions::fromFile(std::string(HVIO_SOURCE_DIR) + "/../configs/runtime/default.yaml");
  EXPECT_EQ(nlohmann::json::parse(o.toJson()), nlohmann::json::parse(frontend::FrontendOptions{}.toJson()));
}

TEST(FrontendOptionsYaml, UnknownAndOutOfRangeKeysAreConfigErrors) {
  const fs::path d = tempDir("opts");
  auto expectError = [&](const std::string& frontend_yaml, const std::string& needle) {
    write(d / "f.yaml",
          "base: " + std::string(HVIO_SOURCE_DIR) + "/../configs/runtime/default.yaml\nfrontend:\n" + frontend_yaml);
    try {
      frontend::FrontendOptions::fromFile((d / "f.yaml").string());
      ADD_FAILURE() << "no error for " << needle;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expectError("  klt:\n    window_pix: 15\n", "unknown key 'frontend.klt.window_pix'");
  expectError("  klt:\n    window_px: 14\n", "klt.window_px");
  expectError("  weight:\n    w_min: 0.0\n", "weight.w_min");
  expectError("  detector:\n    type: orb\n", "detector.type");
  fs::remove_all(d);
}

TEST(EurocCalibration, ReadsTheGenuineFormat) {
  const fs::path d = tempDir("euroc");
  write(d / "mav0" / "cam0" / "sensor.yaml", kSensorYaml);
  std::string right = kSensorYaml;
  right.replace(right.find("-0.0216401454975"), 16, "0.0935");
  right.replace(right.find("radial-tangential"), 17, "equidistant");
  write(d / "mav0" / "cam1" / "sensor.yaml", right);
  const auto s = io::readEurocStereo((d / "mav0").string());
  EXPECT_EQ(s.left.name, "cam0");
  EXPECT_EQ(s.left.width, 752);
  EXPECT_EQ(s.left.height, 480);
  EXPECT_DOUBLE_EQ(s.left.fx, 458.654);
  EXPECT_DOUBLE_EQ(s.left.cy, 248.375);
  EXPECT_EQ(s.left.distortion_model, frontend::DistortionModel::kRadtan);
  EXPECT_DOUBLE_EQ(s.left.distortion[3], 1.76187114e-05);
  EXPECT_DOUBLE_EQ(s.left.T_b_c(0, 1), -0.999880929698);  // row-major
  EXPECT_DOUBLE_EQ(s.left.T_b_c(1, 0), 0.999557249008);
  EXPECT_EQ(s.right.distortion_model, frontend::DistortionModel::kEquidistant);
  EXPECT_NEAR(s.T_c0_c1().translation().norm(), 0.1151, 1e-3);

  std::string broken = kSensorYaml;
  broken.replace(broken.find("intrinsics: [458.654, 457.296, 367.215, 248.375]"), 48, "intrinsics: [458.654, 457.296]");
  write(d / "bad" / "sensor.yaml", broken);
  try {
    io::readEurocCameraYaml((d / "bad" / "sensor.yaml").string());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("intrinsics"), std::string::npos) << e.what();
  }
  EXPECT_THROW(io::readEurocCameraYaml((d / "none.yaml").string()), InputError);
  fs::remove_all(d);
}

TEST(EurocCalibration, RealEurocFilesWhenPresent) {
  const char* shared = std::getenv("HVIO_SHARED_DATA");
  const fs::path mav0 =
      fs::path(shared ? shared : std::string(HVIO_SOURCE_DIR) + "/../../shared/data") / "euroc_v101_micro" / "mav0";
  if (!fs::exists(mav0 / "cam1" / "sensor.yaml")) GTEST_SKIP() << "real EuRoC fixture not found at " << mav0;
  const auto s = io::readEurocStereo(mav0.string());
  EXPECT_NEAR(s.T_c0_c1().translation().norm(), 0.110, 0.002);  // the VI-sensor's 11 cm baseline
  const auto list = io::readAslImageList((mav0 / "cam0").string());
  EXPECT_EQ(list.frames.size(), 45u);
  EXPECT_EQ(io::loadAslImage(list.frames[0]).cols, 752);
}

TEST(AslImageReader, SkipsAndCountsRowsWithoutImages) {
  const fs::path d = tempDir("asl");
  write(d / "cam0" / "data.csv",
        "#timestamp [ns],filename\n1403715273262142976,1403715273262142976.png\n"
        "1403715273312143104,1403715273312143104.png\n1403715273362142976,1403715273362142976.png\n");
  fs::create_directories(d / "cam0" / "data");
  cv::imwrite((d / "cam0" / "data" / "1403715273262142976.png").string(), cv::Mat(4, 6, CV_8U, cv::Scalar(9)));
  cv::imwrite((d / "cam0" / "data" / "1403715273362142976.png").string(), cv::Mat(4, 6, CV_8U, cv::Scalar(9)));
  const auto list = io::readAslImageList((d / "cam0").string());
  ASSERT_EQ(list.frames.size(), 2u);
  EXPECT_EQ(list.missing_images, 1);
  EXPECT_EQ(list.frames[1].t_ns, 1403715273362142976LL);
  EXPECT_EQ(io::loadAslImage(list.frames[0]).at<unsigned char>(0, 0), 9);

  write(d / "cam0" / "data.csv", "#timestamp [ns],filename\n1403715273362142976,a.png\n1403715273262142976,b.png\n");
  EXPECT_THROW(io::readAslImageList((d / "cam0").string()), InputError);
  write(d / "cam0" / "data.csv", "#timestamp [ns],filename\n14037152733.5,a.png\n");
  EXPECT_THROW(io::readAslImageList((d / "cam0").string()), InputError);
  fs::remove_all(d);
}
