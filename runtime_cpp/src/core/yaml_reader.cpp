#include "hvio/core/yaml_reader.h"

#include <fstream>

namespace hvio {

YamlReader YamlReader::fromFile(const std::string& path) {
  std::ifstream probe(path);
  if (!probe) throw ConfigError(path + ": config file not found or not readable");
  try {
    YAML::Node root = YAML::LoadFile(path);
    if (!root.IsMap()) throw ConfigError(path + ": top level must be a mapping of keys");
    return YamlReader(root, path, "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": not valid YAML: " + e.what());
  }
}

YamlReader::YamlReader(YAML::Node node, std::string file, std::string key_path)
    : node_(std::move(node)), file_(std::move(file)), key_path_(std::move(key_path)) {}

std::string YamlReader::where(const std::string& key) const {
  return key_path_.empty() ? key : key_path_ + "." + key;
}

bool YamlReader::has(const std::string& key) const { return bool(node_[key]); }

YAML::Node YamlReader::require(const std::string& key) {
  YAML::Node value = node_[key];
  if (!value) throw ConfigError(file_ + ": missing key '" + where(key) + "'");
  consumed_.insert(key);
  return value;
}

YamlReader YamlReader::child(const std::string& key) {
  YAML::Node value = require(key);
  if (!value.IsMap()) throw ConfigError(file_ + ": key '" + where(key) + "' must be a mapping");
  return YamlReader(value, file_, where(key));
}

void YamlReader::finish() const {
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!consumed_.count(key)) throw ConfigError(file_ + ": unknown key '" + where(key) + "'");
  }
}

}  // namespace hvio
