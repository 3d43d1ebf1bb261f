// Cells of the recordings' CSV files, parsed strictly: the whole cell or an InputError naming
// the file, the line, the column and the value.
#pragma once

#include <string>

#include "hvio/core/conventions.h"

namespace hvio::io {

/// An integer stamp in nanoseconds.
TimeNs stampCell(const std::string& cell, const std::string& path, int line_no, const char* column = "timestamp");

/// A number; an empty cell is NaN (a field the row does not have).
double numberCell(const std::string& cell, const std::string& path, int line_no, const char* column);

}  // namespace hvio::io
