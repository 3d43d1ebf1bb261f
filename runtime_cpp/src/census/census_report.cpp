// census.json and animals.csv from a CensusResult (docs/census.md): coverage is the union of the
// census frames' seabed footprints on a raster of coverage_cell_m; density = count / coverage;
// the density centre is the maximum of a Gaussian kernel density over the covered cells.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "hvio/census/census_runner.h"

namespace hvio::census {

namespace {

constexpr int kMaxRasterCells = 4000;  // per side: a 1-km survey at 0.25 m

struct Raster {
  double x0 = 0, y0 = 0, cell = 1;
  cv::Mat covered;  // CV_8U, rows = y
  Eigen::Vector2d centre(int ix, int iy) const { return {x0 + (ix + 0.5) * cell, y0 + (iy + 0.5) * cell}; }
};

Raster coverage(const CensusResult& r, double cell_m) {
  Raster ras;
  ras.cell = cell_m;
  double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
  for (const auto& poly : r.footprints_w) {
    for (const auto& p : poly) {
      xmin = std::min(xmin, p.x());
      ymin = std::min(ymin, p.y());
      xmax = std::max(xmax, p.x());
      ymax = std::max(ymax, p.y());
    }
  }
  if (xmin > xmax) return ras;
  ras.cell = std::max(cell_m, std::max(xmax - xmin, ymax - ymin) / kMaxRasterCells);
  ras.x0 = std::floor(xmin / ras.cell) * ras.cell;
  ras.y0 = std::floor(ymin / ras.cell) * ras.cell;
  const int nx = static_cast<int>(std::ceil((xmax - ras.x0) / ras.cell)) + 1;
  const int ny = static_cast<int>(std::ceil((ymax - ras.y0) / ras.cell)) + 1;
  ras.covered = cv::Mat::zeros(ny, nx, CV_8U);
  for (const auto& poly : r.footprints_w) {
    std::vector<cv::Point> pts;
    for (const auto& p : poly)
      pts.emplace_back(static_cast<int>(std::lround((p.x() - ras.x0) / ras.cell)),
                       static_cast<int>(std::lround((p.y() - ras.y0) / ras.cell)));
    if (pts.size() >= 3) cv::fillPoly(ras.covered, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(1));
  }
  return ras;
}

// The covered cell of maximum kernel density of `points` (null when none).
nlohmann::json densityCentre(const Raster& ras, const std::vector<Eigen::Vector2d>& points, double sigma_m) {
  if (points.empty() || ras.covered.empty()) return nullptr;
  double best = -1;
  Eigen::Vector2d at(0, 0);
  for (int iy = 0; iy < ras.covered.rows; ++iy) {
    for (int ix = 0; ix < ras.covered.cols; ++ix) {
      if (!ras.covered.at<std::uint8_t>(iy, ix)) continue;
      const Eigen::Vector2d c = ras.centre(ix, iy);
      double d = 0;
      for (const auto& p : points) d += std::exp(-0.5 * (p - c).squaredNorm() / (sigma_m * sigma_m));
      if (d > best) {
        best = d;
        at = c;
      }
    }
  }
  const double peak_per_m2 = best / (2 * M_PI * sigma_m * sigma_m);
  return {{"xy_m", {at.x(), at.y()}}, {"peak_density_per_m2", peak_per_m2}};
}

nlohmann::json gridJson(const CensusResult& r, const CensusOptions& o, const Raster& ras) {
  nlohmann::json cells = nlohmann::json::array();
  if (ras.covered.empty()) return {{"cell_m", o.grid_cell_m}, {"cells", cells}};
  std::map<std::pair<int, int>, std::pair<double, std::map<std::string, int>>> grid;
  const double cell_area = ras.cell * ras.cell;
  for (int iy = 0; iy < ras.covered.rows; ++iy) {
    for (int ix = 0; ix < ras.covered.cols; ++ix) {
      if (!ras.covered.at<std::uint8_t>(iy, ix)) continue;
      const Eigen::Vector2d c = ras.centre(ix, iy);
      grid[{static_cast<int>(std::floor(c.x() / o.grid_cell_m)), static_cast<int>(std::floor(c.y() / o.grid_cell_m))}]
          .first += cell_area;
    }
  }
  for (const Animal& a : r.animals) {
    const auto key = std::make_pair(static_cast<int>(std::floor(a.p_w.x() / o.grid_cell_m)),
                                    static_cast<int>(std::floor(a.p_w.y() / o.grid_cell_m)));
    ++grid[key].second[r.class_names.at(a.class_id)];
  }
  for (const auto& [key, v] : grid) {
    nlohmann::json density = nlohmann::json::object(), counts = nlohmann::json::object();
    int total = 0;
    for (const auto& [name, n] : v.second) {
      counts[name] = n;
      total += n;
      density[name] = v.first > 0 ? n / v.first : 0.0;
    }
    cells.push_back({{"x0_m", key.first * o.grid_cell_m},
                     {"y0_m", key.second * o.grid_cell_m},
                     {"covered_m2", v.first},
                     {"count", total},
                     {"counts", counts},
                     {"density_per_m2", v.first > 0 ? total / v.first : 0.0},
                     {"density_by_species_per_m2", density}});
  }
  return {{"cell_m", o.grid_cell_m}, {"cells", cells}};
}

}  // namespace

nlohmann::json censusSummaryJson(const CensusResult& r, const CensusOptions& o) {
  const Raster ras = coverage(r, o.coverage_cell_m);
  const double area_m2 = ras.covered.empty() ? 0.0 : cv::countNonZero(ras.covered) * ras.cell * ras.cell;
  nlohmann::json species = nlohmann::json::object();
  std::vector<Eigen::Vector2d> all;
  for (size_t c = 0; c < r.class_names.size(); ++c) {
    std::vector<Eigen::Vector2d> pts;
    for (const Animal& a : r.animals)
      if (a.class_id == static_cast<int>(c)) pts.emplace_back(a.p_w.x(), a.p_w.y());
    all.insert(all.end(), pts.begin(), pts.end());
    species[r.class_names[c]] = {{"count", pts.size()},
                                 {"coverage_area_m2", area_m2},
                                 {"density_per_m2", area_m2 > 0 ? pts.size() / area_m2 : 0.0},
                                 {"density_centre", densityCentre(ras, pts, o.density_sigma_m)}};
  }
  nlohmann::json methods = r.counts.depth_methods;
  return {{"source", r.source},
          {"deformed_by_loop_closure", r.deformed},
          {"species", species},
          {"total",
           {{"count", r.animals.size()},
            {"coverage_area_m2", area_m2},
            {"density_per_m2", area_m2 > 0 ? r.animals.size() / area_m2 : 0.0},
            {"density_centre", densityCentre(ras, all, o.density_sigma_m)}}},
          {"coverage_area_m2", area_m2},
          {"grid", gridJson(r, o, ras)},
          {"counts",
           {{"census_frames", r.counts.frames},
            {"keyframes_offered", r.keyframes_offered},
            {"keyframes_skipped", r.keyframes_skipped},
            {"colour_frames", r.colour_frames},
            {"boxes", r.counts.boxes},
            {"boxes_used", r.counts.boxes_used},
            {"tracks", r.counts.tracks},
            {"skipped_score", r.counts.skipped_score},
            {"skipped_small", r.counts.skipped_small},
            {"skipped_border", r.counts.skipped_border},
            {"skipped_no_depth", r.counts.skipped_no_depth},
            {"depth_methods", methods},
            {"max_queue", r.max_queue},
            {"merge_passes", r.counts.merges},
            {"m6_moves", r.counts.placements},
            {"animals_live_at_end", r.counts.animals_live_at_end}}},
          {"storage",
           {{"active_tracks", r.storage.active_tracks},
            {"clusters", r.storage.clusters},
            {"cluster_members", r.storage.members},
            {"anchors", r.storage.anchors},
            {"footprints", r.storage.footprints}}},
          {"thread_cpu_s", r.thread_cpu_s},
          {"detector_cpu_s", r.detector_cpu_s}};
}

std::string animalsCsv(const CensusResult& r) {
  std::ostringstream os;
  os << "id,species,x,y,z,length_m,observations,first_seen_ns,last_seen_ns,depth_method\n";
  for (const Animal& a : r.animals) {
    os << a.id << "," << r.class_names.at(a.class_id) << std::fixed << std::setprecision(4) << "," << a.p_w.x() << ","
       << a.p_w.y() << "," << a.p_w.z() << "," << a.length_m << "," << a.observations << "," << a.first_seen_ns << ","
       << a.last_seen_ns << "," << toString(a.depth_method) << "\n";
  }
  return os.str();
}

}  // namespace hvio::census
