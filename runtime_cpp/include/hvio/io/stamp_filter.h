// Stamps as recordings get them wrong: a row whose stamp does not increase is dropped; a single
// row whose stamp jumps far ahead while the next row goes on from the old clock (a corrupted
// stamp, e.g. 7e18 ns) is dropped; a jump the following rows confirm is kept (a real clock
// jump: the pipeline starts a new segment there).
#pragma once

#include <string>
#include <vector>

#include "hvio/core/conventions.h"

namespace hvio::io {

/// Indices of the rows to drop from `stamps` (in file order), each described in `notes`
/// ("<where>: ..."). max_jump_ns: a forward step larger than this is a jump.
std::vector<size_t> stampOutliers(const std::vector<TimeNs>& stamps, TimeNs max_jump_ns, const std::string& where,
                                  std::vector<std::string>* notes);

/// Removes the rows stampOutliers names; `stamp_of(item)` gives an item's stamp.
template <typename T, typename StampOf>
void dropStampOutliers(std::vector<T>* items, StampOf stamp_of, TimeNs max_jump_ns, const std::string& where,
                       std::vector<std::string>* notes) {
  std::vector<TimeNs> stamps;
  stamps.reserve(items->size());
  for (const auto& x : *items) stamps.push_back(stamp_of(x));
  const std::vector<size_t> drop = stampOutliers(stamps, max_jump_ns, where, notes);
  if (drop.empty()) return;
  std::vector<T> kept;
  kept.reserve(items->size() - drop.size());
  size_t d = 0;
  for (size_t i = 0; i < items->size(); ++i) {
    if (d < drop.size() && drop[d] == i) {
      ++d;
      continue;
    }
    kept.push_back(std::move((*items)[i]));
  }
  *items = std::move(kept);
}

}  // namespace hvio::io
