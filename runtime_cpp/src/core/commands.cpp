#include "hvio/commands.h"

#include <gtsam/config.h>
#include <opencv2/core/version.hpp>

#include "hvio/io/asl_imu_reader.h"
#include "hvio/version.h"

namespace hvio::commands {
namespace {
nlohmann::json vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

nlohmann::json preintegrateAslImu(const std::string& imu_csv, TimeNs t0_ns, TimeNs t1_ns, const RuntimeOptions& options,
                                  const Eigen::Vector3d& bias_accel, const Eigen::Vector3d& bias_gyro) {
  const auto samples = io::readAslImuCsv(imu_csv);
  const auto r =
      backend::preintegrate(samples, t0_ns, t1_ns, options.imu, gtsam::imuBias::ConstantBias(bias_accel, bias_gyro));
  nlohmann::json j;
  j["imu_csv"] = imu_csv;
  j["t0_ns"] = t0_ns;
  j["t1_ns"] = t1_ns;
  j["dt_s"] = r.dt_s;
  j["n_samples"] = r.n_samples;
  j["delta_rotvec_rad"] = vec3(gtsam::Rot3::Logmap(r.delta_R));
  j["delta_p_m"] = vec3(r.delta_p);
  j["delta_v_mps"] = vec3(r.delta_v);
  nlohmann::json sigma = nlohmann::json::array();
  for (int i = 0; i < 15; ++i) sigma.push_back(std::sqrt(r.covariance(i, i)));
  j["sigma_rot_pos_vel_ba_bg"] = sigma;
  return j;
}

nlohmann::json modelInfo(const std::string& model_path, const RuntimeOptions& options) {
  inference::OnnxModel model(model_path, "", options.inference);
  const auto& c = model.contract();
  nlohmann::json j;
  j["model"] = model_path;
  j["contract"] = nlohmann::json::parse(c.raw_json);
  j["onnxruntime_library"] = inference::OnnxModel::runtimeLibraryPath();
  j["onnxruntime_version"] = inference::OnnxModel::runtimeVersion();
  return j;
}

nlohmann::json versions() {
  return {{"hvio_runtime", kVersion},
          {"gtsam", GTSAM_VERSION_STRING},
          {"opencv", CV_VERSION},
          {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION)}};
}

}  // namespace hvio::commands
