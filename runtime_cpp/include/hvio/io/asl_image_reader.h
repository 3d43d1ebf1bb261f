// Reader of an ASL camera folder, mav0/camK/: data.csv ("#timestamp [ns],filename") and the
// images in data/. As in the real EuRoC files, a listed frame may lack its image file: it is
// skipped and counted, not an error.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/core/conventions.h"

namespace hvio::io {

struct AslImageEntry {
  TimeNs t_ns = 0;
  std::string path;  ///< full path of the image file
};

struct AslImageList {
  std::vector<AslImageEntry> frames;  ///< rows whose image exists, in file order
  int missing_images = 0;             ///< rows skipped because the image file is absent
};

/// Throws InputError naming the file, the line and the value for a malformed row or a
/// timestamp that is not increasing.
AslImageList readAslImageList(const std::string& cam_dir);

/// As above for a run: rows whose stamps do not fit (io/stamp_filter.h) are dropped and
/// described in `notes` instead of refusing the recording.
AslImageList readAslImageList(const std::string& cam_dir, TimeNs max_jump_ns, std::vector<std::string>* notes);

/// Loads one image as 8-bit grey; throws InputError if it cannot be decoded.
cv::Mat loadAslImage(const AslImageEntry& entry);

}  // namespace hvio::io
