#include "hvio/core/yaml_reader.h"

#include <cmath>
#include <fstream>
#include <map>

namespace hvio::yaml {
namespace {

[[noreturn]] void wrongType(const YAML::Node& node, const std::string& where, const std::string& key,
                            const std::string& expected) {
  if (!node.IsDefined() || node.IsNull())
    throw ConfigError(where + ": key '" + key + "' has no value, expected " + expected);
  const bool quoted = node.IsScalar() && node.Tag() == "!";
  throw ConfigError(where + ": key '" + key + "' has value '" + text(node) + "'" +
                    (quoted ? " (quoted: a string)" : "") + ", expected " + expected);
}

// A plain (unquoted) scalar: only those may be read as numbers or booleans, as in PyYAML.
bool plainScalar(const YAML::Node& node) { return node.IsScalar() && node.Tag() != "!"; }

template <typename T>
bool convert(const YAML::Node& node, T& out) {
  try {
    out = node.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

// Length of the valid UTF-8 sequence at s[i], 0 if there is none.
std::size_t utf8Length(const std::string& s, std::size_t i) {
  const auto c = static_cast<unsigned char>(s[i]);
  const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
  if (n == 0 || i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return 0;
  }
  return n;
}

// run.json, the Python view and error messages carry text as UTF-8: invalid bytes become '?'.
std::string printable(const std::string& s, bool* was_valid = nullptr) {
  std::string out;
  bool valid = true;
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8Length(s, i);
    if (n == 0) {
      out += '?';
      valid = false;
      ++i;
    } else {
      out.append(s, i, n);
      i += n;
    }
  }
  if (was_valid) *was_valid = valid;
  return out;
}

}  // namespace

YAML::Node loadFile(const std::string& path) {
  std::ifstream probe(path);
  if (!probe) throw ConfigError(path + ": config file not found or not readable");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw ConfigError(path + ": top level must be a mapping of keys");
  return root;
}

YAML::Node parseScalar(const std::string& value, const std::string& where, const std::string& key) {
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError(where + ": key '" + key + "': value '" + value + "' is not valid YAML: " + e.what());
  }
  if (!node.IsScalar() && !node.IsNull()) {
    throw ConfigError(where + ": key '" + key + "' has value '" + value + "', expected a single value");
  }
  return node;
}

std::string where(const std::string& file, const YAML::Node& node) {
  const auto mark = node.Mark();
  return mark.is_null() ? file : file + ":" + std::to_string(mark.line + 1);
}

std::string text(const YAML::Node& node) {
  if (node.IsScalar()) return printable(node.Scalar());
  YAML::Emitter out;
  out << YAML::Flow << node;
  return printable(out.c_str());
}

std::string keyText(const YAML::Node& key, const std::string& file, const std::string& prefix) {
  if (!key.IsScalar()) {
    throw ConfigError(where(file, key) + ": a key under '" + (prefix.empty() ? "top level" : prefix) +
                      "' is not a name: '" + text(key) + "'");
  }
  return printable(key.Scalar());
}

void requireUniqueKeys(const YAML::Node& map, const std::string& file, const std::string& prefix) {
  std::map<std::string, YAML::Node> seen;
  for (const auto& kv : map) {
    const std::string key = keyText(kv.first, file, prefix);
    const auto [it, fresh] = seen.emplace(key, kv.first);
    if (!fresh) {
      const std::string full = prefix.empty() ? key : prefix + "." + key;
      throw ConfigError(file + ": key '" + full + "' appears twice, on lines " +
                        std::to_string(it->second.Mark().line + 1) + " and " +
                        std::to_string(kv.first.Mark().line + 1));
    }
  }
}

bool asBool(const YAML::Node& node, const std::string& where, const std::string& key) {
  bool v = false;
  if (!plainScalar(node) || !convert(node, v)) wrongType(node, where, key, "true or false");
  return v;
}

int asInt(const YAML::Node& node, const std::string& where, const std::string& key) {
  int v = 0;
  if (!plainScalar(node) || !convert(node, v)) wrongType(node, where, key, "an integer");
  return v;
}

double asDouble(const YAML::Node& node, const std::string& where, const std::string& key) {
  double v = 0.0;
  if (!plainScalar(node) || !convert(node, v) || !std::isfinite(v)) wrongType(node, where, key, "a finite number");
  return v;
}

std::string asString(const YAML::Node& node, const std::string& where, const std::string& key) {
  if (!node.IsScalar()) wrongType(node, where, key, "a string");
  bool valid = true;
  const std::string v = printable(node.Scalar(), &valid);
  if (!valid) throw ConfigError(where + ": key '" + key + "' has value '" + v + "', expected UTF-8 text");
  return v;
}

}  // namespace hvio::yaml
