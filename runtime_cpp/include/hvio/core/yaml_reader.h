// Strict YAML reading for option structs: every key must be read exactly once, so an unknown
// key or a missing one is a ConfigError naming the key path and the file.
#pragma once

#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <vector>

#include "hvio/core/errors.h"

namespace hvio {

class YamlReader {
 public:
  /// Loads `path`; throws ConfigError if the file is missing or not YAML.
  static YamlReader fromFile(const std::string& path);
  YamlReader(YAML::Node node, std::string file, std::string key_path);

  template <typename T>
  T get(const std::string& key);                 ///< required key
  YamlReader child(const std::string& key);      ///< required nested mapping
  bool has(const std::string& key) const;

  /// Throws ConfigError for the first key of this mapping that was never read.
  void finish() const;

  const std::string& file() const { return file_; }
  std::string where(const std::string& key) const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string key_path_;
  std::set<std::string> consumed_;
  YAML::Node require(const std::string& key);
};

template <typename T>
T YamlReader::get(const std::string& key) {
  YAML::Node value = require(key);
  try {
    return value.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(file_ + ": key '" + where(key) + "' has value '" + YAML::Dump(value) +
                      "' of the wrong type");
  }
}

}  // namespace hvio
