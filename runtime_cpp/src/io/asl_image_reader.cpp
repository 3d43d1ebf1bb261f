#include "hvio/io/asl_image_reader.h"

#include <sys/stat.h>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "hvio/core/errors.h"
#include "hvio/io/csv_cells.h"
#include "hvio/io/stamp_filter.h"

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

namespace {

struct ImageRow {
  TimeNs t_ns = 0;
  std::string file;
  int line_no = 0;
};

std::vector<ImageRow> readRows(const std::string& csv) {
  std::ifstream in(csv);
  if (!in) throw InputError(csv + ": image list not found or not readable");
  std::vector<ImageRow> rows;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) {
      throw InputError(csv + ":" + std::to_string(line_no) + ": expected 'timestamp,filename', got '" + line + "'");
    }
    const std::string stamp = trim(line.substr(0, comma));
    ImageRow row{stampCell(stamp, csv, line_no), trim(line.substr(comma + 1)), line_no};
    if (row.file.empty()) throw InputError(csv + ":" + std::to_string(line_no) + ": column 'filename' is empty");
    rows.push_back(std::move(row));
  }
  return rows;
}

AslImageList existing(const std::string& cam_dir, const std::vector<ImageRow>& rows) {
  AslImageList list;
  for (const auto& row : rows) {
    const std::string path = cam_dir + "/data/" + row.file;
    if (!isFile(path)) {
      ++list.missing_images;
      continue;
    }
    list.frames.push_back({row.t_ns, path});
  }
  return list;
}

}  // namespace

AslImageList readAslImageList(const std::string& cam_dir) {
  const std::string csv = cam_dir + "/data.csv";
  const std::vector<ImageRow> rows = readRows(csv);
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].t_ns <= rows[i - 1].t_ns) {
      throw InputError(csv + ":" + std::to_string(rows[i].line_no) + ": column 'timestamp' value " +
                       std::to_string(rows[i].t_ns) + " ns is not after the previous row's " +
                       std::to_string(rows[i - 1].t_ns) + " ns");
    }
  }
  return existing(cam_dir, rows);
}

AslImageList readAslImageList(const std::string& cam_dir, TimeNs max_jump_ns, std::vector<std::string>* notes) {
  const std::string csv = cam_dir + "/data.csv";
  std::vector<ImageRow> rows = readRows(csv);
  dropStampOutliers(
      &rows, [](const ImageRow& r) { return r.t_ns; }, max_jump_ns, csv, notes);
  return existing(cam_dir, rows);
}

cv::Mat loadAslImage(const AslImageEntry& entry) {
  cv::Mat img = cv::imread(entry.path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw InputError(entry.path + ": image cannot be decoded");
  return img;
}

}  // namespace hvio::io
