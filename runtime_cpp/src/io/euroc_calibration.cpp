#include "hvio/io/euroc_calibration.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "hvio/core/errors.h"

namespace hvio::io {
namespace {

YAML::Node field(const YAML::Node& root, const std::string& key, const std::string& path) {
  const YAML::Node v = root[key];
  if (!v) throw InputError(path + ": missing field '" + key + "'");
  return v;
}

std::vector<double> numbers(const YAML::Node& v, const std::string& key, size_t n, const std::string& path) {
  if (!v.IsSequence() || v.size() != n) {
    throw InputError(path + ": field '" + key + "' must be a list of " + std::to_string(n) + " numbers, got '" +
                     YAML::Dump(v) + "'");
  }
  std::vector<double> out;
  for (const auto& x : v) {
    try {
      out.push_back(x.as<double>());
    } catch (const YAML::Exception&) {
      throw InputError(path + ": field '" + key + "' has value '" + YAML::Dump(x) + "', not a number");
    }
    if (!std::isfinite(out.back())) throw InputError(path + ": field '" + key + "' has a value that is not finite");
  }
  return out;
}

}  // namespace

frontend::CameraCalibration readEurocCameraYaml(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": camera calibration file not found or not readable");
  // EuRoC files open with OpenCV's "%YAML:1.0" directive, which is not YAML 1.2: drop it.
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("%YAML", 0) == 0) continue;
    text << line << '\n';
  }
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw InputError(path + ": top level must be a mapping");

  frontend::CameraCalibration c;
  c.name = name;
  if (c.name.empty()) {
    // mav0/cam0/sensor.yaml -> "cam0"
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash);
    const auto slash2 = dir.find_last_of('/');
    c.name = slash2 == std::string::npos ? dir : dir.substr(slash2 + 1);
    if (c.name.empty()) c.name = "cam";
  }
  if (root["sensor_type"] && root["sensor_type"].as<std::string>() != "camera") {
    throw InputError(path + ": field 'sensor_type' is '" + root["sensor_type"].as<std::string>() + "', not 'camera'");
  }
  if (root["camera_model"] && root["camera_model"].as<std::string>() != "pinhole") {
    throw InputError(path + ": field 'camera_model' is '" + root["camera_model"].as<std::string>() +
                     "'; only 'pinhole' is supported");
  }
  const YAML::Node T = field(root, "T_BS", path);
  const std::vector<double> t = numbers(field(T, "data", path + " T_BS"), "T_BS.data", 16, path);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) c.T_b_c(r, k) = t[4 * r + k];  // row-major
  const std::vector<double> res = numbers(field(root, "resolution", path), "resolution", 2, path);
  c.width = static_cast<int>(res[0]);
  c.height = static_cast<int>(res[1]);
  const std::vector<double> k = numbers(field(root, "intrinsics", path), "intrinsics", 4, path);
  c.fx = k[0];
  c.fy = k[1];
  c.cx = k[2];
  c.cy = k[3];
  const std::string model = field(root, "distortion_model", path).as<std::string>();
  if (model == "radial-tangential" || model == "radtan") {
    c.distortion_model = frontend::DistortionModel::kRadtan;
  } else if (model == "equidistant" || model == "fisheye") {
    c.distortion_model = frontend::DistortionModel::kEquidistant;
  } else if (model == "none") {
    c.distortion_model = frontend::DistortionModel::kNone;
  } else {
    throw InputError(path + ": field 'distortion_model' has value '" + model +
                     "', not one of radial-tangential, equidistant, none");
  }
  if (c.distortion_model != frontend::DistortionModel::kNone) {
    const std::vector<double> d =
        numbers(field(root, "distortion_coefficients", path), "distortion_coefficients", 4, path);
    for (int i = 0; i < 4; ++i) c.distortion[i] = d[i];
  }
  try {
    c.validate();
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  return c;
}

frontend::StereoCalibration readEurocStereo(const std::string& mav0_dir) {
  frontend::StereoCalibration s;
  s.left = readEurocCameraYaml(mav0_dir + "/cam0/sensor.yaml", "cam0");
  s.right = readEurocCameraYaml(mav0_dir + "/cam1/sensor.yaml", "cam1");
  return s;
}

}  // namespace hvio::io
