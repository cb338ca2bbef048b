#include "detect/camera_aided.hpp"

#include <algorithm>

namespace lidvel::detect {

std::vector<int> FrustumPoints(const PointCloud& pts, const std::vector<double>& height, const Box2D& b, const Iso3& T_W_C,
                               const CameraIntrinsics& K, const CameraAidedOptions& o, const ClusterOptions& g) {
  const Iso3 T_C_W = T_W_C.inverse();
  const Vec3 cam = T_W_C.translation();
  std::vector<std::pair<double, int>> depth;   // (camera depth, index)
  for (size_t i = 0; i < pts.size(); ++i) {
    if (height[i] < g.ground_threshold_m || height[i] > g.max_height_m) continue;
    if ((pts.xyz[i] - cam).head<2>().norm() > g.max_range_m) continue;
    const Vec3 p = T_C_W * pts.xyz[i];
    if (p.z() < 0.5) continue;
    const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
    if (u < b.x1 - o.frustum_margin_px || u > b.x2 + o.frustum_margin_px || v < b.y1 - o.frustum_margin_px ||
        v > b.y2 + o.frustum_margin_px)
      continue;
    depth.emplace_back(p.z(), static_cast<int>(i));
  }
  if (depth.empty()) return {};
  std::sort(depth.begin(), depth.end());
  // Clusters of depth split at gaps; the nearest one holding a dominant share is the object
  // (the background behind it, or a thin occluder in front, is the rest).
  std::vector<std::pair<size_t, size_t>> runs;   // [begin, end)
  size_t start = 0;
  for (size_t i = 1; i <= depth.size(); ++i)
    if (i == depth.size() || depth[i].first - depth[i - 1].first > o.depth_gap_m) {
      runs.emplace_back(start, i);
      start = i;
    }
  size_t largest = 0;
  for (const auto& [a, e] : runs) largest = std::max(largest, e - a);
  for (const auto& [a, e] : runs) {
    if (static_cast<double>(e - a) < o.dominant_fraction * static_cast<double>(largest)) continue;
    if (static_cast<int>(e - a) < o.min_points) return {};
    std::vector<int> out;
    for (size_t i = a; i < e; ++i) out.push_back(depth[i].second);
    std::sort(out.begin(), out.end());
    return out;
  }
  return {};
}

std::vector<Detection> CameraAidedDetector::Detect(const FrameContext& f) {
  std::vector<Detection> dets = lidar_ ? lidar_->Detect(f) : std::vector<Detection>{};
  if (!f.camera) return dets;   // (a 2D detector that needs the pixels returns nothing without them)
  std::vector<Box2D> boxes;
  for (const Box2D& b : image_->Detect(f))
    if (b.score >= o_.min_score) boxes.push_back(b);
  if (boxes.empty()) return dets;
  std::vector<std::optional<Box2D>> projected;
  // Each box moved to the image's instant before it is projected (at 10 m/s the mid-frame box is
  // 0.5 m from where a frame-start image sees the object).
  for (const Detection& d : dets) projected.push_back(ProjectBox(AtImageTime(f, d.box, d.t), f.T_W_C, *f.camera));
  const std::vector<int> match = AssociateByIou(projected, boxes, o_.min_iou);
  std::vector<bool> used(boxes.size(), false);
  for (size_t i = 0; i < dets.size(); ++i)
    if (match[i] >= 0) {
      dets[i].roi = boxes[static_cast<size_t>(match[i])];
      used[static_cast<size_t>(match[i])] = true;
    }
  // Seeds from the unmatched 2D boxes that no 3D box already overlaps.
  std::vector<size_t> seeds;
  for (size_t j = 0; j < boxes.size(); ++j) {
    if (used[j]) continue;
    bool overlapped = false;
    for (const auto& p : projected) overlapped |= p && Iou2D(*p, boxes[j]) > 0.1;
    if (!overlapped) seeds.push_back(j);
  }
  if (seeds.empty()) return dets;
  const GroundModel ground = FitGround(*f.points_world, f.sensor_world, ground_);
  std::vector<double> height(f.points_world->size());
  for (size_t i = 0; i < height.size(); ++i) height[i] = ground.HeightAbove(f.points_world->xyz[i]);
  for (size_t j : seeds) {
    const std::vector<int> idx = FrustumPoints(*f.points_world, height, boxes[j], f.T_W_C, *f.camera, o_, ground_);
    if (idx.empty()) continue;
    std::vector<Vec3> pts;
    for (int i : idx) pts.push_back(f.points_world->xyz[static_cast<size_t>(i)]);
    std::optional<Detection> d = FootprintBox(pts, ground, 0.5 * (f.t0 + f.t1), ground_);
    if (!d) continue;
    const auto back = ProjectBox(AtImageTime(f, d->box, d->t), f.T_W_C, *f.camera);
    if (!back || Iou2D(*back, boxes[j]) < o_.min_seed_iou) continue;
    d->cls = boxes[j].cls;
    d->score = boxes[j].score;
    d->roi = boxes[j];
    dets.push_back(*d);
  }
  return dets;
}

std::vector<Box2D> FileDetector2D::Detect(const FrameContext& frame) {
  const auto it = boxes_.find(frame.frame);
  return it == boxes_.end() ? std::vector<Box2D>{} : it->second;
}

}  // namespace lidvel::detect
