#include "hvio/core/option_table.h"

#include <sstream>

#include "hvio/core/format.h"

namespace hvio::options {
namespace {

std::string number(double v) { return significant(v, 6); }  // as a stream prints it

}  // namespace

const char* typeName(ValueType type) {
  switch (type) {
    case ValueType::Bool:
      return "bool";
    case ValueType::Int:
      return "int";
    case ValueType::Double:
      return "float";
    case ValueType::String:
      return "str";
    case ValueType::Choice:
      return "choice";
  }
  return "?";
}

bool Bounds::contains(double v) const {
  if (std::isnan(v)) return false;
  const bool lo = min_open ? v > min : v >= min;
  const bool hi = max_open ? v < max : v <= max;
  return lo && hi;
}

std::string Bounds::describe() const {
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (!has_min && !has_max) return "any";
  if (!has_max) return (min_open ? "> " : ">= ") + number(min);
  if (!has_min) return (max_open ? "< " : "<= ") + number(max);
  return std::string("in ") + (min_open ? "(" : "[") + number(min) + ", " + number(max) + (max_open ? ")" : "]");
}

std::string Origins::of(const std::string& key) const {
  const auto it = where_.find(key);
  return it == where_.end() ? fallback_ : it->second;
}

void require(bool ok, const Origins& at, const std::string& key, const nlohmann::json& value, const std::string& rule,
             const std::string& other) {
  if (ok) return;
  const std::string shown = value.is_string() ? value.get<std::string>() : value.dump();
  const std::string also = other.empty() ? "" : "; " + other + " from " + at.of(other);
  throw ConfigError(at.of(key) + ": key '" + key + "' has value '" + shown + "', must be " + rule + also);
}

namespace detail {

void checkBounds(const Bounds& b, double v, const std::string& text, const std::string& where, const std::string& key) {
  if (!b.contains(v)) {
    throw ConfigError(where + ": key '" + key + "' has value '" + text + "', must be " + b.describe());
  }
}

std::string choiceList(const std::vector<std::string>& choices) {
  std::string out;
  for (const auto& c : choices) out += (out.empty() ? "" : " | ") + c;
  return out;
}

}  // namespace detail
}  // namespace hvio::options
