#include "hvio/io/asl_image_reader.h"

#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>

#include "hvio/core/errors.h"

namespace hvio::io {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

bool isFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

}  // namespace

AslImageList readAslImageList(const std::string& cam_dir) {
  const std::string csv = cam_dir + "/data.csv";
  std::ifstream in(csv);
  if (!in) throw InputError(csv + ": image list not found or not readable");
  AslImageList list;
  std::string line;
  int line_no = 0;
  bool have_last = false;
  TimeNs last = 0;
  while (std::getline(in, line)) {
    ++line_no;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) {
      throw InputError(csv + ":" + std::to_string(line_no) + ": expected 'timestamp,filename', got '" + line + "'");
    }
    const std::string stamp = trim(line.substr(0, comma));
    const std::string file = trim(line.substr(comma + 1));
    TimeNs t = 0;
    try {
      size_t used = 0;
      t = std::stoll(stamp, &used);
      if (used != stamp.size()) throw std::invalid_argument(stamp);
    } catch (const std::exception&) {
      throw InputError(csv + ":" + std::to_string(line_no) + ": column 'timestamp' has value '" + stamp +
                       "', not an integer of nanoseconds");
    }
    if (file.empty()) throw InputError(csv + ":" + std::to_string(line_no) + ": column 'filename' is empty");
    if (have_last && t <= last) {
      throw InputError(csv + ":" + std::to_string(line_no) + ": column 'timestamp' value " + std::to_string(t) +
                       " ns is not after the previous row's " + std::to_string(last) + " ns");
    }
    have_last = true;
    last = t;
    const std::string path = cam_dir + "/data/" + file;
    if (!isFile(path)) {
      ++list.missing_images;
      continue;
    }
    list.frames.push_back({t, path});
  }
  return list;
}

cv::Mat loadAslImage(const AslImageEntry& entry) {
  cv::Mat img = cv::imread(entry.path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw InputError(entry.path + ": image cannot be decoded");
  return img;
}

}  // namespace hvio::io
