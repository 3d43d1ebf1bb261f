#include "hvio/io/stamp_filter.h"

namespace hvio::io {

namespace {

// Does the clock continue at `next` from `from` (a forward step of at most max_jump_ns)?
bool continues(TimeNs from, TimeNs next, TimeNs max_jump_ns) { return next > from && next - from <= max_jump_ns; }

}  // namespace

std::vector<size_t> stampOutliers(const std::vector<TimeNs>& t, TimeNs max_jump_ns, const std::string& where,
                                  std::vector<std::string>* notes) {
  std::vector<size_t> drop;
  auto note = [&](size_t i, const std::string& why) {
    drop.push_back(i);
    if (notes)
      notes->push_back(where + ": row " + std::to_string(i + 1) + " stamp " + std::to_string(t[i]) + " ns " + why);
  };
  bool have_last = false;
  TimeNs last = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    const bool has_next = i + 1 < t.size();
    if (!have_last) {
      // The first row has no past: it is an outlier if the next two agree with each other, not with it.
      if (has_next && i + 2 < t.size() && !continues(t[i], t[i + 1], max_jump_ns) &&
          continues(t[i + 1], t[i + 2], max_jump_ns)) {
        note(i, "does not fit the rows after it; dropped");
        continue;
      }
      have_last = true;
      last = t[i];
      continue;
    }
    if (t[i] <= last) {
      note(i, "is not after the previous row's " + std::to_string(last) + " ns; dropped");
      continue;
    }
    if (t[i] - last > max_jump_ns && has_next && continues(last, t[i + 1], max_jump_ns)) {
      note(i,
           "jumps ahead while the next row goes on from " + std::to_string(last) + " ns (a corrupted stamp); dropped");
      continue;
    }
    last = t[i];
  }
  return drop;
}

}  // namespace hvio::io
