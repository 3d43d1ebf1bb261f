// Runtime config loading through the option tables: shipped overlays resolve and their echo is
// a valid config; overlays, duplicate keys, --set overrides and relations are strict and name
// the file (and line, or the --set), the key and the value.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "hvio/core/errors.h"
#include "hvio/runtime_options.h"

namespace fs = std::filesystem;

namespace {

const fs::path kConfigs = fs::path(HVIO_SOURCE_DIR) / ".." / "configs" / "runtime";

// Named after the running test: ctest -j runs tests as parallel processes sharing TempDir().
fs::path tempDir() {
  const fs::path d = fs::path(::testing::TempDir()) /
                     (std::string("cfg_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path.string();
}

nlohmann::json resolved(const std::string& path, const std::vector<std::string>& overrides = {}) {
  return nlohmann::json::parse(hvio::RuntimeOptions::load(path, overrides).toJson());
}

// The ConfigError of loading `path`; fails the test if there is none.
std::string errorOf(const std::string& path, const std::vector<std::string>& overrides = {}) {
  try {
    hvio::RuntimeOptions::load(path, overrides);
  } catch (const hvio::ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for " << path;
  return "";
}

#define EXPECT_HAS(text, fragment) EXPECT_NE(std::string(text).find(fragment), std::string::npos) << (text)

}  // namespace

TEST(RuntimeConfig, ShippedConfigsResolveAndTheirEchoIsAValidConfig) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(kConfigs)) {
    if (entry.path().extension() != ".yaml") continue;
    ++n;
    const auto j = resolved(entry.path().string());
    EXPECT_EQ(j["name"], entry.path().stem().string());
    // run.json's echo, read back as a config of its own (JSON is YAML), resolves to itself.
    const std::string echo = write(tempDir() / (entry.path().stem().string() + "_echo.yaml"), j.dump(2));
    EXPECT_EQ(resolved(echo), j) << entry.path();
  }
  EXPECT_EQ(n, 13);  // harbor_aqualoc (docs/simulator.md) is the 13th
}

TEST(RuntimeConfig, DefaultYamlDiffersFromTheBuiltInsOnlyWhereItSaysSo) {
  const auto file = resolved((kConfigs / "default.yaml").string());
  const auto built_in = nlohmann::json::parse(hvio::RuntimeOptions{}.toJson());
  const auto diff = nlohmann::json::diff(built_in, file);
  std::set<std::string> changed;
  for (const auto& d : diff) changed.insert(d["path"].get<std::string>());
  EXPECT_EQ(changed,
            (std::set<std::string>{"/name", "/estimator/min_keyframe_interval_s", "/estimator/solver_iterations"}));
}

TEST(RuntimeConfig, EmptyPathIsTheBuiltInDefaults) {
  const auto o = hvio::RuntimeOptions::load("");
  EXPECT_EQ(o.name, "built-in defaults");
  EXPECT_EQ(o.estimator.weight_mode, hvio::backend::WeightMode::Handmade);
  EXPECT_EQ(o.estimator.lag_s, o.smoother.lag_s);
}

TEST(RuntimeConfig, OverlayInheritsItsBaseAndOverridesIt) {
  const fs::path d = tempDir();
  write(d / "base.yaml", "name: base\nestimator:\n  huber_k: 2.0\n  factorization: qr\nsmoother:\n  lag_s: 3.0\n");
  write(d / "mid" / "mid.yaml", "base: ../base.yaml\nname: mid\nestimator:\n  huber_k: 3.0\n");
  const std::string top = write(d / "top.yaml", "base: mid/mid.yaml\nfrontend:\n  klt:\n    window_px: 21\n");
  const auto o = hvio::RuntimeOptions::load(top);
  EXPECT_EQ(o.name, "mid");                    // inherited from the nearest file that sets it
  EXPECT_DOUBLE_EQ(o.estimator.huber_k, 3.0);  // mid over base
  EXPECT_EQ(o.estimator.factorization, hvio::backend::Factorization::Qr);
  EXPECT_DOUBLE_EQ(o.smoother.lag_s, 3.0);
  EXPECT_DOUBLE_EQ(o.estimator.lag_s, 3.0);  // one window length
  EXPECT_EQ(o.frontend.klt.window_px, 21);
  EXPECT_EQ(o.frontend.klt.pyramid_levels, hvio::frontend::KltOptions{}.pyramid_levels);  // built-in
}

TEST(RuntimeConfig, OverlayErrorsNameTheFileLineKeyAndValue) {
  const fs::path d = tempDir();
  write(d / "base.yaml", "name: base\n");
  const std::string unknown = write(d / "u.yaml", "base: base.yaml\nfrontend:\n  klt:\n    window_pix: 15\n");
  EXPECT_HAS(errorOf(unknown), unknown + ":4: unknown key 'frontend.klt.window_pix'");
  const std::string typed = write(d / "t.yaml", "base: base.yaml\nsmoother:\n  lag_s: two\n");
  EXPECT_HAS(errorOf(typed), typed + ":3: key 'smoother.lag_s' has value 'two', expected a finite number");
  const std::string range = write(d / "r.yaml", "base: base.yaml\nestimator:\n  huber_k: -1\n");
  EXPECT_HAS(errorOf(range), range + ":3: key 'estimator.huber_k' has value '-1', must be > 0");
  const std::string choice = write(d / "c.yaml", "estimator:\n  factorization: lu\n");
  EXPECT_HAS(errorOf(choice), "key 'estimator.factorization' has value 'lu', expected one of cholesky | qr");
  const std::string nan = write(d / "n.yaml", "imu:\n  gravity_mps2: .nan\n");
  EXPECT_HAS(errorOf(nan), "key 'imu.gravity_mps2' has value '.nan', expected a finite number");
  const std::string quoted = write(d / "q.yaml", "inference:\n  intra_op_threads: \"2\"\n");
  EXPECT_HAS(errorOf(quoted), "key 'inference.intra_op_threads' has value '2' (quoted: a string)");
  const std::string section = write(d / "s.yaml", "estimator: 3\n");
  EXPECT_HAS(errorOf(section), "key 'estimator' must be a mapping");
  // A bad key in the base is reported against the base.
  write(d / "bad_base.yaml", "estimator:\n  huber_k: 0\n");
  const std::string over = write(d / "o.yaml", "base: bad_base.yaml\n");
  EXPECT_HAS(errorOf(over), (d / "bad_base.yaml").string() + ":2: key 'estimator.huber_k' has value '0'");
}

TEST(RuntimeConfig, BadBasesAreConfigErrors) {
  const fs::path d = tempDir();
  const std::string missing = write(d / "m.yaml", "base: nope.yaml\n");
  EXPECT_HAS(errorOf(missing), missing + ":1: key 'base' has value 'nope.yaml': no such file");
  write(d / "a.yaml", "base: b.yaml\n");
  const std::string cycle = write(d / "b.yaml", "base: a.yaml\n");
  EXPECT_HAS(errorOf(cycle), "cycle");
  const std::string self = write(d / "self.yaml", "base: self.yaml\n");
  EXPECT_HAS(errorOf(self), "cycle");
  const std::string listed = write(d / "l.yaml", "base: [a.yaml]\n");
  EXPECT_HAS(errorOf(listed), "key 'base' has value '[a.yaml]', expected a string");
  const std::string nested = write(d / "x.yaml", "estimator:\n  base: a.yaml\n");
  EXPECT_HAS(errorOf(nested), "unknown key 'estimator.base'");
  EXPECT_HAS(errorOf((d / "absent.yaml").string()), "not found");
  const std::string not_map = write(d / "list.yaml", "- 1\n- 2\n");
  EXPECT_HAS(errorOf(not_map), "top level must be a mapping");
}

TEST(RuntimeConfig, DuplicateKeysNameTheKeyAndBothLines) {
  const fs::path d = tempDir();
  const std::string top = write(d / "t.yaml", "name: a\nsmoother:\n  lag_s: 2\nname: b\n");
  EXPECT_HAS(errorOf(top), top + ": key 'name' appears twice, on lines 1 and 4");
  const std::string nested = write(d / "n.yaml", "estimator:\n  huber_k: 1\n  use_huber: true\n  huber_k: 2\n");
  EXPECT_HAS(errorOf(nested), nested + ": key 'estimator.huber_k' appears twice, on lines 2 and 4");
  const std::string sections = write(d / "s.yaml", "imu:\n  gravity_mps2: 9.8\nimu:\n  gravity_mps2: 9.7\n");
  EXPECT_HAS(errorOf(sections), "key 'imu' appears twice, on lines 1 and 3");
  const std::string base = write(d / "b.yaml", "base: x.yaml\nbase: y.yaml\n");
  EXPECT_HAS(errorOf(base), "key 'base' appears twice, on lines 1 and 2");
}

TEST(RuntimeConfig, OverridesGoThroughTheSameChecks) {
  const std::string def = (kConfigs / "default.yaml").string();
  const auto o = hvio::RuntimeOptions::load(def, {"estimator.weight_mode=uniform", "estimator.huber_k=2",
                                                  "estimator.huber_k=2.5", "frontend.klt.window_px=21"});
  EXPECT_EQ(o.estimator.weight_mode, hvio::backend::WeightMode::Uniform);
  EXPECT_DOUBLE_EQ(o.estimator.huber_k, 2.5);  // the last one wins
  EXPECT_EQ(o.frontend.klt.window_px, 21);
  EXPECT_EQ(resolved(def, {"estimator.weight_mode=uniform"})["estimator"]["weight_mode"], "uniform");
  EXPECT_HAS(errorOf(def, {"estimator.wieght_mode=uniform"}),
             "--set estimator.wieght_mode=uniform: unknown key 'estimator.wieght_mode'");
  EXPECT_HAS(errorOf(def, {"estimator.weight_mode=best"}),
             "--set estimator.weight_mode=best: key 'estimator.weight_mode' has value 'best', expected one of");
  EXPECT_HAS(errorOf(def, {"estimator.huber_k=-3"}), "key 'estimator.huber_k' has value '-3', must be > 0");
  EXPECT_HAS(errorOf(def, {"estimator.huber_k"}), "--set estimator.huber_k: expected section.key=value");
  EXPECT_HAS(errorOf(def, {"estimator.huber_k="}), "key 'estimator.huber_k' has no value");
  EXPECT_HAS(errorOf(def, {"estimator=3"}), "unknown key 'estimator'");
  EXPECT_HAS(errorOf(def, {"estimator.huber_k={a: 1}"}), "expected a single value");
  // A relation broken by an override names the override.
  EXPECT_HAS(errorOf(def, {"estimator.min_keyframe_interval_s=0.3"}),
             "--set estimator.min_keyframe_interval_s=0.3: key 'estimator.min_keyframe_interval_s' has value "
             "'0.3', must be <= estimator.keyframe_interval_s (0.25)");
}

TEST(RuntimeConfig, RelationsNameWhereTheKeyWasSet) {
  const fs::path d = tempDir();
  const std::string kf =
      write(d / "k.yaml", "estimator:\n  keyframe_interval_s: 0.1\n  min_keyframe_interval_s: 0.2\n");
  EXPECT_HAS(errorOf(kf), kf + ":3: key 'estimator.min_keyframe_interval_s' has value '0.2', must be <=");
  const std::string lag = write(d / "l.yaml", "smoother:\n  lag_s: 0.4\n");
  EXPECT_HAS(errorOf(lag),
             lag + ":2: key 'smoother.lag_s' has value '0.4', must be >= 2 estimator.keyframe_interval_s");
  const std::string snr = write(d / "s.yaml", "frontend:\n  klt:\n    min_track_snr: 3\n    highpass_px: 8\n");
  EXPECT_HAS(errorOf(snr), snr + ":3: key 'frontend.klt.min_track_snr' has value '3.0', must be 0 when");
  const std::string odd = write(d / "o.yaml", "frontend:\n  klt:\n    window_px: 14\n");
  EXPECT_HAS(errorOf(odd), "key 'frontend.klt.window_px' has value '14', must be odd");
  const std::string levels = write(d / "p.yaml", "frontend:\n  stereo:\n    pyramid_levels: 5\n");
  EXPECT_HAS(errorOf(levels), "key 'frontend.stereo.pyramid_levels' has value '5', must be <= klt.pyramid_levels (3)");
}

TEST(RuntimeConfig, TableIsConsistent) {
  const auto& table = hvio::RuntimeOptions::table();
  std::set<std::string> keys;
  for (const auto& f : table) EXPECT_TRUE(keys.insert(f.key).second) << "key twice in the table: " << f.key;
  // Every built-in default passes its own row's range, and the echo holds exactly the table's keys.
  EXPECT_NO_THROW(hvio::options::checkRanges(table, hvio::RuntimeOptions{}, hvio::options::Origins{}));
  const auto echo = nlohmann::json::parse(hvio::RuntimeOptions{}.toJson()).flatten();
  std::set<std::string> echoed;
  for (const auto& [pointer, value] : echo.items()) {
    std::string k = pointer.substr(1);
    for (auto& c : k) c = c == '/' ? '.' : c;
    echoed.insert(k);
  }
  EXPECT_EQ(echoed, keys);
  const auto rows = hvio::options::describe(table);
  EXPECT_EQ(rows.size(), table.size());
  for (const auto& r : rows) EXPECT_FALSE(r["doc"].get<std::string>().empty()) << r["key"];
}

TEST(RuntimeConfig, ProgrammaticFrontendOptionsAreRangeChecked) {
  hvio::frontend::FrontendOptions o;
  o.detector.max_features = 0;
  try {
    o.validate("FrontendOptions");
    FAIL() << "no error";
  } catch (const hvio::ConfigError& e) {
    EXPECT_HAS(e.what(), "FrontendOptions: key 'frontend.detector.max_features' has value '0', must be >= 1");
  }
}
