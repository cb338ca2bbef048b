// One of the two translation units that include PCL (the other is io/pcd.cpp): the RANSAC ground plane.
#include <opencv2/imgproc.hpp>
#include <pcl/ModelCoefficients.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "detect/cluster.hpp"
#include "detect/box_fit.hpp"

namespace lidvel::detect {

Eigen::Vector4d FitGroundPlane(const PointCloud& in, const Vec3& s, const ClusterOptions& options) {
  // Candidates for the ground: points below the sensor within range.
  pcl::PointCloud<pcl::PointXYZ>::Ptr low(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Vec3& p : in.xyz)
    if ((p - s).head<2>().norm() < options.max_range_m && p.z() < s.z() - 1.0)
      low->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  // Ground plane: RANSAC, normal within 15° of vertical; fallback to the lowest returns' level.
  Eigen::Vector4d plane(0, 0, 1, -(s.z() - 1.8));
  if (low->size() > 50) {
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setAxis(Eigen::Vector3f::UnitZ());
    seg.setEpsAngle(15.0 * kDegToRad);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(0.1);
    seg.setMaxIterations(100);
    pcl::ModelCoefficients coeffs;
    pcl::PointIndices inliers;
    seg.setInputCloud(low);
    seg.segment(inliers, coeffs);
    if (coeffs.values.size() == 4 && inliers.indices.size() > 30) {
      plane = Eigen::Vector4d(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]);
      if (plane.z() < 0) plane = -plane;
      plane /= plane.head<3>().norm();
    }
  }
  return plane;
}

std::vector<Detection> ClusterDetector::Detect(const FrameContext& f) {
  const PointCloud& in = *f.points_world;
  const Vec3 s = f.sensor_world;
  const GroundModel ground = FitGround(in, s, options_);
  std::vector<Vec3> obj;
  std::vector<size_t> back;
  for (size_t i = 0; i < in.size(); ++i) {
    const Vec3& p = in.xyz[i];
    const double hgt = ground.HeightAbove(p);
    if ((p - s).head<2>().norm() > options_.max_range_m || hgt < options_.ground_threshold_m || hgt > options_.max_height_m)
      continue;
    obj.push_back(p);
    back.push_back(i);
  }
  std::vector<Detection> out;
  if (obj.size() < static_cast<size_t>(options_.min_points)) return out;
  std::vector<std::vector<Vec3>> parts;
  // Each part's indices into obj, kept only for the occlusion tests.
  const OcclusionOptions& occ = options_.occlusion;
  const bool occlusion = occ.faces || occ.widen_hidden;
  std::vector<std::vector<size_t>> members;
  const RangeTolerance by_range{s, options_.cluster_tolerance_per_m};
  for (std::vector<size_t>& idx : EuclideanClusters(obj, options_.cluster_tolerance_m, options_.voxel_m, by_range)) {
    if (idx.size() < static_cast<size_t>(options_.min_points) || idx.size() > static_cast<size_t>(options_.max_points)) continue;
    if (occlusion) members.push_back(idx);
    for (size_t& i : idx) i = back[i];
    if (options_.deskew_with_tracks) {
      parts.push_back(DeskewedCluster(in, idx, 0.5 * (f.t1 - f.t0), f));
      continue;
    }
    parts.emplace_back();
    for (size_t i : idx) parts.back().push_back(in.xyz[i]);
  }
  MergeAlongRays(parts, s, options_, occlusion ? &members : nullptr, &f);
  std::optional<OcclusionGrid> grid;
  if (occlusion) {
    std::vector<int> label(obj.size(), -1);
    for (size_t c = 0; c < members.size(); ++c)
      for (size_t i : members[c]) label[i] = static_cast<int>(c);
    grid.emplace(obj, label, s, occ);
  }
  for (size_t c = 0; c < parts.size(); ++c) {
    const std::vector<Vec3>& pts = parts[c];
    Vec3 centroid = Vec3::Zero();
    for (const Vec3& p : pts) centroid += p;
    centroid /= static_cast<double>(std::max<size_t>(1, pts.size()));
    auto d = FootprintBox(pts, ground, 0.5 * (f.t0 + f.t1), options_, PredictedVelocityAt(f, centroid));
    if (!d) continue;
    const int l = static_cast<int>(c);
    if (occ.faces) {
      std::vector<double> heights(pts.size());
      for (size_t j = 0; j < pts.size(); ++j) heights[j] = ground.HeightAbove(pts[j]);
      d->hidden_faces = TestFaces(*grid, d->box, pts, members[c], l, occ, heights);
    }
    if (occ.widen_hidden && grid->HiddenShare(members[c], l) >= occ.min_fraction) {
      d->occluded = true;
      d->center_sigma_m = std::max(d->center_sigma_m, d->center_sigma_along_m);
    }
    out.push_back(*d);
  }
  return out;
}

GroundModel FitGround(const PointCloud& in, const Vec3& s, const ClusterOptions& options) {
  if (options.ground.kind == GroundKind::kPlane) return GroundModel(FitGroundPlane(in, s, options));
  // The grid spans the clustering range: beyond it (no return is clustered there) a level plane
  // 1.8 m below the sensor, without the RANSAC.
  GroundOptions g = options.ground;
  g.extent_m = std::max(g.extent_m, options.max_range_m);
  return GroundModel::FitGrid(in, s, Eigen::Vector4d(0, 0, 1, -(s.z() - 1.8)), g);
}

std::optional<Detection> FootprintBox(const std::vector<Vec3>& pts, const GroundModel& gm, double t,
                                      const ClusterOptions& options, const Vec3& motion) {
  if (pts.empty()) return std::nullopt;
  std::vector<Eigen::Vector2d> xy;
  for (const Vec3& p : pts) xy.emplace_back(p.x(), p.y());
  const Rectangle fit = options.box_fit == BoxFit::kLShape ? LShapeRectangle(xy) : MinAreaRectangle(xy);
  const double l = fit.length, w = fit.width;
  // The box stands on the plane under its centre; on the grid, on the lowest ground under its
  // returns — the cells at its edges, whose ground comes from the road beside it (the grid lifts
  // the ground under an object's middle by up to max_grade × its half-width).
  double ground = gm.grid() ? 1e9 : gm.GroundZ(fit.centre.x(), fit.centre.y()), h = -1e9;
  if (gm.grid())
    for (const Vec3& p : pts) ground = std::min(ground, gm.GroundZ(p.x(), p.y()));
  for (const Vec3& p : pts) h = std::max(h, gm.grid() ? p.z() - ground : gm.HeightAbove(p));
  if (l > options.max_length_m || w > options.max_width_m || h < options.min_height_m || h > options.max_box_height_m)
    return std::nullopt;
  if (l < 1.0 && w < 1.0 && h > 2.2) return std::nullopt;  // a pole, not a pedestrian
  Rectangle r = fit;
  const double speed = motion.head<2>().norm();
  if (options.motion_heading_max_length_m > 0 && l <= options.motion_heading_max_length_m && speed > 0 &&
      speed >= options.motion_heading_min_speed_mps) {
    const Rectangle along = RectangleAtHeading(xy, std::atan2(motion.y(), motion.x()));
    if (along.width <= options.motion_heading_max_width_m) r = along;
  }
  Detection d;
  d.t = t;
  d.box.bottom_center = Vec3(r.centre.x(), r.centre.y(), ground);
  d.box.yaw = WrapAngle(r.yaw);
  d.box.l = std::max(r.length, 0.3);
  d.box.w = std::max(r.width, 0.3);
  d.box.h = h;
  d.cls = l > 6.0 ? "truck" : l > 2.6 ? "car" : l > 1.2 ? "cyclist" : "pedestrian";
  d.center_sigma_m = options.center_sigma_m;
  d.center_sigma_along_m = options.center_sigma_along_m;
  d.fitted_to_points = true;
  d.score = std::min(0.95, 0.5 + 0.001 * static_cast<double>(pts.size()));
  return d;
}

}  // namespace lidvel::detect
