// One table per options struct: each row names a key, the member it fills, its type, its range
// or allowed values and a one-line doc. The table drives YAML parsing, range checks, the echo
// into run.json (toJson), `hvio check-config --list` and the Python view, so a key is written
// once. Defaults are the struct's member initialisers, read from a default-constructed object.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "hvio/core/yaml_reader.h"

namespace hvio::options {

enum class ValueType { Bool, Int, Double, String, Choice };
const char* typeName(ValueType type);

/// Numeric range of an Int or Double key; an open end excludes its bound. Doubles must be finite.
struct Bounds {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;

  static Bounds any() { return {}; }
  static Bounds positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Bounds atLeast(double min) { return {min, std::numeric_limits<double>::infinity(), false, false}; }
  static Bounds closed(double min, double max) { return {min, max, false, false}; }
  static Bounds open(double min, double max) { return {min, max, true, true}; }
  static Bounds leftOpen(double min, double max) { return {min, max, true, false}; }  ///< (min, max]

  bool contains(double v) const;
  std::string describe() const;  ///< "> 0", ">= 1", "in [0, 1]", "any"
};

/// Where each value was set ("file:line" or "--set key=value"), so that a check made after all
/// files and overrides are merged (a relation between keys) names the place to fix.
class Origins {
 public:
  explicit Origins(std::string fallback = "built-in default") : fallback_(std::move(fallback)) {}
  void set(const std::string& key, std::string where) { where_[key] = std::move(where); }
  std::string of(const std::string& key) const;

 private:
  std::map<std::string, std::string> where_;
  std::string fallback_;
};

/// Throws ConfigError "<where key was set>: key '<key>' has value '<value>', must be <rule>";
/// a relation names where the `other` key it compares with was set, too.
void require(bool ok, const Origins& at, const std::string& key, const nlohmann::json& value, const std::string& rule,
             const std::string& other = "");

/// One row: `key` is dotted relative to S. read() parses a YAML value into the member (type and
/// range checked, errors prefixed by `where` and naming `shown_key`); get() gives it as JSON.
template <class S>
struct Field {
  std::string key;
  ValueType type = ValueType::Double;
  Bounds bounds;
  std::vector<std::string> choices;
  std::string doc;
  std::function<void(S&, const YAML::Node&, const std::string& where, const std::string& shown_key)> read;
  std::function<nlohmann::json(const S&)> get;
};
template <class S>
using Table = std::vector<Field<S>>;

namespace detail {
// Range check of a parsed number; the message quotes the value as it was written.
void checkBounds(const Bounds& b, double v, const std::string& text, const std::string& where, const std::string& key);
std::string choiceList(const std::vector<std::string>& choices);
}  // namespace detail

template <class S, class T>
Field<S> number(const char* key, T S::*member, Bounds bounds, const char* doc) {
  static_assert(std::is_same_v<T, int> || std::is_same_v<T, double>, "number() takes int or double members");
  constexpr bool is_int = std::is_same_v<T, int>;
  Field<S> f{key, is_int ? ValueType::Int : ValueType::Double, bounds, {}, doc, {}, {}};
  f.read = [member, bounds](S& s, const YAML::Node& n, const std::string& where, const std::string& k) {
    const T v = is_int ? T(yaml::asInt(n, where, k)) : T(yaml::asDouble(n, where, k));
    detail::checkBounds(bounds, double(v), yaml::text(n), where, k);
    s.*member = v;
  };
  f.get = [member](const S& s) { return nlohmann::json(s.*member); };
  return f;
}

template <class S>
Field<S> flag(const char* key, bool S::*member, const char* doc) {
  Field<S> f{key, ValueType::Bool, Bounds::any(), {}, doc, {}, {}};
  f.read = [member](S& s, const YAML::Node& n, const std::string& where, const std::string& k) {
    s.*member = yaml::asBool(n, where, k);
  };
  f.get = [member](const S& s) { return nlohmann::json(s.*member); };
  return f;
}

template <class S>
Field<S> text(const char* key, std::string S::*member, const char* doc) {
  Field<S> f{key, ValueType::String, Bounds::any(), {}, doc, {}, {}};
  f.read = [member](S& s, const YAML::Node& n, const std::string& where, const std::string& k) {
    s.*member = yaml::asString(n, where, k);
  };
  f.get = [member](const S& s) { return nlohmann::json(s.*member); };
  return f;
}

/// An enum member parsed once from one of `names`, echoed as its name.
template <class S, class E>
Field<S> choice(const char* key, E S::*member, std::vector<std::pair<E, std::string>> names, const char* doc) {
  std::vector<std::string> choices;
  for (const auto& [value, name] : names) choices.push_back(name);
  Field<S> f{key, ValueType::Choice, Bounds::any(), choices, doc, {}, {}};
  f.read = [member, names, choices](S& s, const YAML::Node& n, const std::string& where, const std::string& k) {
    const std::string v = yaml::asString(n, where, k);
    for (const auto& [value, name] : names) {
      if (name == v) {
        s.*member = value;
        return;
      }
    }
    throw ConfigError(where + ": key '" + k + "' has value '" + v + "', expected one of " +
                      detail::choiceList(choices));
  };
  f.get = [member, names](const S& s) {
    for (const auto& [value, name] : names) {
      if (value == s.*member) return nlohmann::json(name);
    }
    return nlohmann::json(nullptr);  // not reachable: every enumerator has a name
  };
  return f;
}

/// The rows of `inner` as rows of Outer, under `prefix` ("klt" -> "klt.window_px").
template <class Outer, class Inner>
Table<Outer> nest(const std::string& prefix, Inner Outer::*member, const Table<Inner>& inner) {
  Table<Outer> out;
  for (const auto& f : inner) {
    Field<Outer> g{prefix + "." + f.key, f.type, f.bounds, f.choices, f.doc, {}, {}};
    g.read = [member, read = f.read](Outer& o, const YAML::Node& n, const std::string& where, const std::string& k) {
      read(o.*member, n, where, k);
    };
    g.get = [member, get = f.get](const Outer& o) { return get(o.*member); };
    out.push_back(std::move(g));
  }
  return out;
}

template <class S>
void append(Table<S>& to, const Table<S>& rows) {
  to.insert(to.end(), rows.begin(), rows.end());
}

/// Applies a YAML mapping onto `s`: every key must be a row (or a section above rows), each
/// value is type- and range-checked, and `at` records the line that set it. `reserved` keys
/// at the top level are the caller's (`base`). Errors name `file`, the line, key and value.
template <class S>
void apply(const Table<S>& table, S& s, const YAML::Node& map, const std::string& file, Origins& at,
           const std::set<std::string>& reserved = {}, const std::string& prefix = "") {
  yaml::requireUniqueKeys(map, file, prefix);
  for (const auto& kv : map) {
    const std::string key = yaml::keyText(kv.first, file, prefix);
    if (prefix.empty() && reserved.count(key)) continue;
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    const std::string where = yaml::where(file, kv.first);
    const Field<S>* row = nullptr;
    bool section = false;
    for (const auto& f : table) {
      if (f.key == full) row = &f;
      if (f.key.rfind(full + ".", 0) == 0) section = true;
    }
    if (row) {
      row->read(s, kv.second, where, full);
      at.set(full, where);
    } else if (!section) {
      throw ConfigError(where + ": unknown key '" + full + "'");
    } else if (!kv.second.IsMap()) {
      throw ConfigError(where + ": key '" + full + "' must be a mapping of keys");
    } else {
      apply(table, s, kv.second, file, at, reserved, full);
    }
  }
}

/// Applies one `section.key=value` override (the value read as a YAML scalar, so the same type
/// and range rules hold as in a file). Unknown key or bad value: ConfigError naming it.
template <class S>
void applyOverride(const Table<S>& table, S& s, const std::string& assignment, Origins& at) {
  const std::string where = "--set " + assignment;
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError(where + ": expected section.key=value");
  }
  const std::string key = assignment.substr(0, eq);
  for (const auto& f : table) {
    if (f.key == key) {
      f.read(s, yaml::parseScalar(assignment.substr(eq + 1), where, key), where, key);
      at.set(key, where);
      return;
    }
  }
  throw ConfigError(where + ": unknown key '" + key + "' (hvio check-config --list shows the keys)");
}

/// Range checks of every row on values set in code (no file): throws ConfigError naming the
/// key as `prefix` + key and where `at` says it was set.
template <class S>
void checkRanges(const Table<S>& table, const S& s, const Origins& at, const std::string& prefix = "") {
  for (const auto& f : table) {
    if (f.type != ValueType::Int && f.type != ValueType::Double) continue;
    const double v = f.get(s).template get<double>();
    const std::string key = prefix + f.key;
    require(f.bounds.contains(v), at, key, f.get(s), f.bounds.describe());
  }
}

/// Every row's value as nested JSON ({"klt": {"window_px": 15}, ...}).
template <class S>
nlohmann::json toJson(const Table<S>& table, const S& s) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& f : table) {
    std::string pointer = "/" + f.key;
    for (auto& c : pointer) c = c == '.' ? '/' : c;
    j[nlohmann::json::json_pointer(pointer)] = f.get(s);
  }
  return j;
}

/// The table for people and for Python: key, type, range or choices, default (from S{}), doc.
template <class S>
nlohmann::json describe(const Table<S>& table) {
  const S defaults{};
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& f : table) {
    nlohmann::json r = {{"key", f.key}, {"type", typeName(f.type)}, {"default", f.get(defaults)}, {"doc", f.doc}};
    if (f.type == ValueType::Int || f.type == ValueType::Double) {
      r["allowed"] = f.bounds.describe();
      r["min"] = std::isfinite(f.bounds.min) ? nlohmann::json(f.bounds.min) : nlohmann::json(nullptr);
      r["max"] = std::isfinite(f.bounds.max) ? nlohmann::json(f.bounds.max) : nlohmann::json(nullptr);
      r["min_open"] = f.bounds.min_open;
      r["max_open"] = f.bounds.max_open;
    } else if (f.type == ValueType::Choice) {
      r["allowed"] = detail::choiceList(f.choices);
      r["choices"] = f.choices;
    } else {
      r["allowed"] = f.type == ValueType::Bool ? "true | false" : "any string";
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace hvio::options
