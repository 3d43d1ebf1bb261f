#include "hvio/io/csv_cells.h"

#include <limits>
#include <stdexcept>

#include "hvio/core/errors.h"

namespace hvio::io {

TimeNs stampCell(const std::string& cell, const std::string& path, int line_no, const char* column) {
  try {
    size_t used = 0;
    const TimeNs t = std::stoll(cell, &used);
    if (used != cell.size()) throw std::invalid_argument(cell);
    return t;
  } catch (const std::exception&) {
    throw InputError(path + ":" + std::to_string(line_no) + ": column '" + column + "' has value '" + cell +
                     "', not an integer of nanoseconds");
  }
}

double numberCell(const std::string& cell, const std::string& path, int line_no, const char* column) {
  if (cell.empty() || cell == "\r") return std::numeric_limits<double>::quiet_NaN();
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used != cell.size() && cell.substr(used) != "\r") throw std::invalid_argument(cell);
    return v;
  } catch (const std::exception&) {
    throw InputError(path + ":" + std::to_string(line_no) + ": column '" + column + "' has value '" + cell +
                     "', not a number");
  }
}

}  // namespace hvio::io
