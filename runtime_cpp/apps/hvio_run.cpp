// hvio-run: the onboard runtime's command-line program (no Python needed on the vehicle).
// Errors are typed in the library; this main() is the one place that maps them to exit codes.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "hvio/commands.h"
#include "hvio/core/errors.h"
#include "hvio/pipeline/recording_run.h"

namespace {

constexpr const char* kUsage = R"(usage: hvio-run <command> [options]

commands:
  version                                  versions of the runtime and its libraries (JSON)
  check-config --config YAML [--set K=V]...
                                           validate a runtime config and print it resolved
  preintegrate --imu CSV --t0-ns N --t1-ns N [--config YAML] [--set K=V]...
                                           IMU pre-integration of an ASL imu0/data.csv (JSON)
  model-info --model ONNX [--config YAML]  load a model, check its contract, print it (JSON)
  run --seq ASL_DIR --config YAML --out DIR [--max-duration-s S] [--set K=V]... [--overwrite]
                                           front-end + estimator on an ASL folder; writes the
                                           run folder (trajectory.tum, keyframes.tum,
                                           landmarks.ply, timing.csv, run.json) beside DIR and
                                           moves it there complete; a non-empty DIR is refused
                                           without --overwrite. Exit 5 when run.json's status
                                           is failed, 130 when interrupted (Ctrl-C)

--set section.key=value (repeatable) overrides one config key, e.g.
  --set estimator.weight_mode=uniform; it is checked as a line of the file would be.
exit codes: 0 ok, 1 bad input, 2 bad command line, 3 bad config, 4 bad model, 5 runtime failure
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The flags each command takes; any other is refused (a typo must not be silently ignored).
const std::map<std::string, std::set<std::string>> kCommandFlags = {
    {"version", {}},
    {"check-config", {"config", "set"}},
    {"preintegrate", {"imu", "t0-ns", "t1-ns", "config", "set"}},
    {"model-info", {"model", "config", "set"}},
    {"run", {"seq", "config", "out", "max-duration-s", "set", "overwrite"}},
};
// Flags that take no value.
const std::set<std::string> kSwitches = {"overwrite"};

// Ctrl-C: the run stops within a frame and its folder says interrupted.
std::atomic<bool> g_stop{false};
void onSigint(int) { g_stop = true; }

struct Flags {
  std::map<std::string, std::string> values;
  std::vector<std::string> sets;  ///< --set K=V, in order
};

Flags parseFlags(int argc, char** argv, int first, const std::set<std::string>& known) {
  Flags flags;
  for (int i = first; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + arg + "'");
    const std::string key = arg.substr(2);
    if (!known.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "--" : ", --") + k;
      throw UsageError("unknown flag " + arg + " (this command takes: " + (list.empty() ? "none" : list) + ")");
    }
    if (kSwitches.count(key)) {
      if (!flags.values.emplace(key, "1").second) throw UsageError("flag " + arg + " given twice");
      continue;
    }
    if (i + 1 >= argc) throw UsageError("flag " + arg + " needs a value");
    const std::string value = argv[++i];
    if (key == "set") {
      flags.sets.push_back(value);
    } else if (!flags.values.emplace(key, value).second) {
      throw UsageError("flag " + arg + " given twice");
    }
  }
  return flags;
}

std::string need(const Flags& flags, const std::string& key) {
  auto it = flags.values.find(key);
  if (it == flags.values.end()) throw UsageError("missing --" + key);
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

double parseSeconds(const std::string& flag, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v) || v < 0.0) {
    throw UsageError("--" + flag + " must be a number of seconds >= 0, got '" + value + "'");
  }
  return v;
}

// --config (else the built-in defaults) with the --set overrides on top.
hvio::RuntimeOptions optionsFrom(const Flags& flags) {
  auto it = flags.values.find("config");
  return hvio::RuntimeOptions::load(it == flags.values.end() ? "" : it->second, flags.sets);
}

// hvio-run run: the run folder is staged and moved into place; status failed exits 5,
// degraded prints its reasons on stderr.
int runCommand(const Flags& flags) {
  hvio::pipeline::RunRequest req;
  req.sequence_dir = need(flags, "seq");
  const std::string out = need(flags, "out");
  req.config_path = need(flags, "config");
  if (flags.values.count("max-duration-s")) {
    req.max_duration_s = parseSeconds("max-duration-s", flags.values.at("max-duration-s"));
  }
  const auto options = optionsFrom(flags);
  hvio::pipeline::StagedFolder folder(out, flags.values.count("overwrite") > 0);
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
  std::cout << nlohmann::json{{"status", summary["status"]},
                              {"counts", summary["counts"]},
                              {"timing", summary["timing"]},
                              {"failures", summary["failures"]}}
                   .dump(2)
            << "\n";
  const std::string status = summary["status"];
  if (status != "ok") std::cerr << "hvio-run: run " << status << ": " << summary["reasons"].dump() << "\n";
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
  for (int i = 2; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::cout << kUsage;
      return 0;
    }
  }
  try {
    const auto known = kCommandFlags.find(command);
    if (known == kCommandFlags.end()) throw UsageError("unknown command '" + command + "'");
    const auto flags = parseFlags(argc, argv, 2, known->second);
    if (command == "version") {
      std::cout << hvio::commands::versions().dump(2) << "\n";
    } else if (command == "check-config") {
      need(flags, "config");
      std::cout << optionsFrom(flags).toJson() << "\n";
    } else if (command == "preintegrate") {
      const auto options = optionsFrom(flags);
      std::cout << hvio::commands::preintegrateAslImu(need(flags, "imu"), parseNs("t0-ns", need(flags, "t0-ns")),
                                                      parseNs("t1-ns", need(flags, "t1-ns")), options)
                       .dump(2)
                << "\n";
    } else if (command == "model-info") {
      std::cout << hvio::commands::modelInfo(need(flags, "model"), optionsFrom(flags)).dump(2) << "\n";
    } else if (command == "run") {
      return runCommand(flags);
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
