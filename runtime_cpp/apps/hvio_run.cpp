// hvio-run: the onboard runtime's command-line program (no Python needed on the vehicle).
// Errors are typed in the library; this main() is the one place that maps them to exit codes.
#include <atomic>
#include <csignal>
#include <cstring>
#include <iostream>
#include <map>
#include <string>

#include "hvio/commands.h"
#include "hvio/core/errors.h"
#include "hvio/pipeline/recording_run.h"

namespace {

constexpr const char* kUsage = R"(usage: hvio-run <command> [options]

commands:
  version                                  versions of the runtime and its libraries (JSON)
  check-config --config YAML               validate a runtime config and print it resolved
  preintegrate --imu CSV --t0-ns N --t1-ns N [--config YAML]
                                           IMU pre-integration of an ASL imu0/data.csv (JSON)
  model-info --model ONNX [--config YAML]  load a model, check its contract, print it (JSON)
  run --seq ASL_DIR --config YAML --out DIR [--max-duration-s S]
                                           front-end + estimator on an ASL folder; writes the
                                           run folder (trajectory.tum, keyframes.tum,
                                           landmarks.ply, timing.csv, run.json)

exit codes: 0 ok, 1 bad input, 2 bad command line, 3 bad config, 4 bad model, 5 runtime failure
)";

// Ctrl-C: the run stops within a frame and its folder says interrupted.
std::atomic<bool> g_stop{false};
void onSigint(int) { g_stop = true; }

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::map<std::string, std::string> parseFlags(int argc, char** argv, int first) {
  std::map<std::string, std::string> flags;
  for (int i = first; i < argc; ++i) {
    std::string key = argv[i];
    if (key.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + key + "'");
    if (i + 1 >= argc) throw UsageError("flag " + key + " needs a value");
    flags[key.substr(2)] = argv[++i];
  }
  return flags;
}

std::string need(const std::map<std::string, std::string>& flags, const std::string& key) {
  auto it = flags.find(key);
  if (it == flags.end()) throw UsageError("missing --" + key);
  return it->second;
}

hvio::TimeNs parseNs(const std::string& flag, const std::string& value) {
  try {
    size_t used = 0;
    long long v = std::stoll(value, &used);
    if (used != value.size()) throw std::invalid_argument(value);
    return v;
  } catch (const std::exception&) {
    throw UsageError("--" + flag + " must be an integer number of nanoseconds, got '" + value + "'");
  }
}

hvio::RuntimeOptions optionsFrom(const std::map<std::string, std::string>& flags) {
  auto it = flags.find("config");
  if (it != flags.end()) return hvio::RuntimeOptions::fromFile(it->second);
  hvio::RuntimeOptions defaults;
  defaults.name = "built-in defaults";
  return defaults;
}

// hvio-run run: the run folder is staged and moved into place; status failed exits 5,
// degraded prints its reasons on stderr.
int runCommand(const std::map<std::string, std::string>& flags) {
  hvio::pipeline::RunRequest req;
  req.sequence_dir = need(flags, "seq");
  const std::string out = need(flags, "out");
  req.config_path = need(flags, "config");
  if (flags.count("max-duration-s")) req.max_duration_s = std::stod(flags.at("max-duration-s"));
  const bool overwrite = flags.count("overwrite") && flags.at("overwrite") != "0";
  const auto options = hvio::RuntimeOptions::fromFile(req.config_path);
  hvio::pipeline::StagedFolder folder(out, overwrite);
  req.out_dir = folder.path();
  req.stop = &g_stop;
  std::signal(SIGINT, onSigint);
  nlohmann::json summary;
  try {
    summary = hvio::pipeline::runAslSequence(req, options);
  } catch (...) {
    if (folder.written()) folder.commit();  // the failed run's run.json says why
    throw;
  }
  folder.commit();
  std::cout << nlohmann::json{{"status", summary["status"]}, {"counts", summary["counts"]},
                              {"timing", summary["timing"]}, {"failures", summary["failures"]}}.dump(2)
            << "\n";
  const std::string status = summary["status"];
  if (status != "ok") {
    std::cerr << "hvio-run: run " << status << ": " << summary["reasons"].dump() << "\n";
  }
  if (g_stop) return 130;  // interrupted (Ctrl-C), as a shell reports SIGINT
  return status == "failed" ? 5 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  try {
    const auto flags = parseFlags(argc, argv, 2);
    if (command == "version") {
      std::cout << hvio::commands::versions().dump(2) << "\n";
    } else if (command == "check-config") {
      std::cout << hvio::RuntimeOptions::fromFile(need(flags, "config")).toJson() << "\n";
    } else if (command == "preintegrate") {
      const auto options = optionsFrom(flags);
      std::cout << hvio::commands::preintegrateAslImu(need(flags, "imu"),
                                                      parseNs("t0-ns", need(flags, "t0-ns")),
                                                      parseNs("t1-ns", need(flags, "t1-ns")),
                                                      options)
                       .dump(2)
                << "\n";
    } else if (command == "model-info") {
      std::cout << hvio::commands::modelInfo(need(flags, "model"), optionsFrom(flags)).dump(2) << "\n";
    } else if (command == "run") {
      return runCommand(flags);
    } else {
      throw UsageError("unknown command '" + command + "'");
    }
  } catch (const UsageError& e) {
    std::cerr << "hvio-run: " << e.what() << "\n\n" << kUsage;
    return 2;
  } catch (const hvio::Error& e) {
    std::cerr << "hvio-run: error: " << e.what() << "\n";
    return e.exitCode();
  } catch (const std::exception& e) {
    std::cerr << "hvio-run: internal error: " << e.what() << "\n";
    return 5;
  }
  return 0;
}
