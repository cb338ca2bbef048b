#pragma once
// The ground under the model-free detector (issue 18). One RANSAC plane (FitGroundPlane) holds on
// a flat road; kerbs, slopes and ramps need the ground where each return is. The grid model: the
// horizontal plane around the sensor in cells, each cell's ground the lowest of
//   (a cell's robust lowest return) + max_grade · (distance between the cells)
// over the cells within reach — the lower envelope of the returns under a bounded slope, the
// morphological ground filter of airborne lidar (Zhang et al., IEEE TGRS 2003) in one pass. The
// ground rises along a slope gentler than max_grade as its returns do; a kerb's step is a slope
// over a cell's width; a car's cells, whose lowest returns are its sills and wheels, take the
// ground from the road beside it. A cell with no returns within reach keeps the global plane.
#include <Eigen/Core>
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::detect {

enum class GroundKind { kPlane, kGrid };

struct GroundOptions {
  GroundKind kind = GroundKind::kGrid;
  double cell_m = 1.0;
  double max_grade = 0.15;   // the ground rises at most this much a metre (15 %: 8.5°)
  double reach_m = 4.0;      // a cell takes the ground from the cells this far (a truck's half-width and more)
  int rank = 1;              // a cell's robust lowest return: its (rank + 1)-th lowest (one stray return does not sink it)
  double extent_m = 60.0;    // the grid spans this far around the sensor (at least cluster.max_range_m); beyond, the global plane
};

// Heights above the ground: the global plane n·p + d = 0 (n up, unit) or the grid's.
class GroundModel {
 public:
  explicit GroundModel(const Eigen::Vector4d& plane) : global_(plane) {}
  // The grid model fitted to `points_world` around `sensor_world`, the global plane its fallback.
  static GroundModel FitGrid(const PointCloud& points_world, const Vec3& sensor_world, const Eigen::Vector4d& global,
                             const GroundOptions& options);

  // The height of the ground at (x, y); p's height above it (along the vertical for the grid,
  // along the plane's normal for the plane).
  double GroundZ(double x, double y) const;
  double HeightAbove(const Vec3& p) const;
  const Eigen::Vector4d& global() const { return global_; }
  bool grid() const { return nx_ > 0; }
  int cells_with_ground() const;   // cells holding a ground height of their own (not the global plane)

 private:
  int Cell(double x, double y) const;   // -1: outside the grid

  Eigen::Vector4d global_;
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<double> ground_;   // per cell; NaN: the global plane
};

}  // namespace lidvel::detect
