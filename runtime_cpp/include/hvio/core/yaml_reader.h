// Strict YAML pieces for the option tables (option_table.h): loading a file, refusing duplicate
// keys, and reading one scalar as a typed value. Every error is a ConfigError naming the file
// and line (or the --set flag), the dotted key and the value as written.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "hvio/core/errors.h"

namespace hvio::yaml {

/// Loads `path`; ConfigError if it is missing, not YAML or not a mapping of keys.
YAML::Node loadFile(const std::string& path);
/// Parses an override's value ("2.5", "qr", "true") as a YAML scalar; ConfigError otherwise.
YAML::Node parseScalar(const std::string& value, const std::string& where, const std::string& key);

/// "file:line" of a node (the line of its key for a mapping's key node).
std::string where(const std::string& file, const YAML::Node& node);
/// A value as written: the scalar's text, else its YAML on one line.
std::string text(const YAML::Node& node);
/// A mapping key as text; ConfigError if it is not a scalar.
std::string keyText(const YAML::Node& key, const std::string& file, const std::string& prefix);
/// ConfigError naming the key and both lines if `map` holds a key twice (yaml-cpp keeps both
/// and `node[key]` would silently take the first; PyYAML takes the last).
void requireUniqueKeys(const YAML::Node& map, const std::string& file, const std::string& prefix);

// Typed reads of one value; quoted scalars ("3") are strings, never numbers or booleans.
bool asBool(const YAML::Node& node, const std::string& where, const std::string& key);
int asInt(const YAML::Node& node, const std::string& where, const std::string& key);
double asDouble(const YAML::Node& node, const std::string& where, const std::string& key);  ///< finite
std::string asString(const YAML::Node& node, const std::string& where, const std::string& key);

}  // namespace hvio::yaml
