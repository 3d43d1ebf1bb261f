// Numbers in messages and reports: fixed decimals, so an event reads "1.000 s", not "1".
#pragma once

#include <sstream>
#include <string>

namespace hvio {

inline std::string fixed(double v, int decimals) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(decimals);
  os << v;
  return os.str();
}

}  // namespace hvio
