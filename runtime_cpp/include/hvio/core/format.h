// Numbers in messages and reports, one formatting for the runtime: fixed decimals where the
// unit sets the scale ("1.000 s"), significant digits where it does not.
#pragma once

#include <sstream>
#include <string>

namespace hvio {

/// Up to `digits` significant digits ("0.25", "1.2e+20"): sizes whose scale is not known ahead.
inline std::string significant(double v, int digits) {
  std::ostringstream os;
  os.precision(digits);
  os << v;
  return os.str();
}

inline std::string fixed(double v, int decimals) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(decimals);
  os << v;
  return os.str();
}

}  // namespace hvio
