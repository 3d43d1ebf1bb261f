#include "hvio/runtime_options.h"

#include <nlohmann/json.hpp>

namespace hvio {

RuntimeOptions RuntimeOptions::fromFile(const std::string& path) {
  YamlReader root = YamlReader::fromFile(path);
  RuntimeOptions o;
  o.name = root.get<std::string>("name");
  o.imu = backend::ImuNoiseOptions::fromYaml(root.child("imu"));
  {
    YamlReader s = root.child("smoother");
    o.smoother.lag_s = s.get<double>("lag_s");
    s.finish();
    if (!(o.smoother.lag_s > 0.0)) {
      throw ConfigError(path + ": key 'smoother.lag_s' must be > 0, got " + std::to_string(o.smoother.lag_s));
    }
  }
  {
    YamlReader inf = root.child("inference");
    o.inference.library_path = inf.get<std::string>("onnx_library");
    o.inference.intra_op_threads = inf.get<int>("intra_op_threads");
    inf.finish();
    if (o.inference.intra_op_threads < 1) {
      throw ConfigError(path + ": key 'inference.intra_op_threads' must be >= 1, got " +
                        std::to_string(o.inference.intra_op_threads));
    }
  }
  root.finish();
  return o;
}

std::string RuntimeOptions::toJson() const {
  nlohmann::json j;
  j["name"] = name;
  j["imu"] = {{"gyro_noise_density", imu.gyro_noise_density},
              {"accel_noise_density", imu.accel_noise_density},
              {"gyro_random_walk", imu.gyro_random_walk},
              {"accel_random_walk", imu.accel_random_walk},
              {"integration_sigma", imu.integration_sigma},
              {"gravity_mps2", imu.gravity_mps2}};
  j["smoother"] = {{"lag_s", smoother.lag_s}};
  j["inference"] = {{"onnx_library", inference.library_path},
                    {"intra_op_threads", inference.intra_op_threads}};
  return j.dump(2);
}

}  // namespace hvio
