#include "track/tracker.hpp"

#include <algorithm>

#include "geometry/assignment.hpp"

namespace lidvel::track {

// Costs: 1 − IoU for overlapping pairs (in [0, 1)), 1 + d/gate for pairs that only pass the centre
// gate (so overlap always wins), forbidden beyond.
constexpr double kForbidden = 1e6;

void Tracker::Predict(double t) {
  for (Track& tr : tracks_) {
    tr.kf_before_predict = tr.kf;
    tr.kf.Predict(t);
  }
}

std::vector<Detection> Tracker::MergeSplitDetections(std::vector<Detection> dets) const {
  if (!o_.merge_split_detections) return dets;
  std::vector<bool> used(dets.size(), false);
  std::vector<Detection> merged;
  for (const Track& tr : tracks_) {
    if (!Reportable(tr)) continue;
    const Box3 pred = tr.kf.box();
    // A part's centre within half the slack of the predicted box, and the part overlapping it (a
    // cyclist riding just clear of a car's side is not part of the car).
    std::vector<size_t> inside;
    for (size_t d = 0; d < dets.size(); ++d)
      if (!used[d] && pred.Contains(dets[d].box.center(), 0.5 * o_.merge_slack_m) && Iou3d(dets[d].box, pred) > 0) inside.push_back(d);
    if (inside.size() < 2) continue;
    // The union in the track's axes.
    const double c = std::cos(pred.yaw), s = std::sin(pred.yaw);
    double u0 = 1e18, u1 = -1e18, v0 = 1e18, v1 = -1e18, top = -1e18, bottom = 1e18;
    for (size_t d : inside)
      for (int k = 0; k < 4; ++k) {
        const Vec3 p = dets[d].box.Corners()[static_cast<size_t>(k)];
        const double u = c * p.x() + s * p.y(), v = -s * p.x() + c * p.y();
        u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
        bottom = std::min(bottom, dets[d].box.bottom_center.z());
        top = std::max(top, dets[d].box.bottom_center.z() + dets[d].box.h);
      }
    if (u1 - u0 > pred.l + o_.merge_slack_m || v1 - v0 > pred.w + o_.merge_slack_m) continue;
    size_t best = inside.front();
    for (size_t d : inside)
      if (dets[d].score > dets[best].score) best = d;
    Detection m = dets[best];
    const double uc = 0.5 * (u0 + u1), vc = 0.5 * (v0 + v1);
    m.box.bottom_center = Vec3(c * uc - s * vc, s * uc + c * vc, bottom);
    m.box.yaw = pred.yaw;
    m.box.l = u1 - u0;
    m.box.w = v1 - v0;
    m.box.h = top - bottom;
    m.hidden_faces = {};   // the parts' faces are not the union's (a cabin's near face is its own car's shadow)
    for (size_t d : inside) used[d] = true;
    merged.push_back(m);
  }
  // The converse: one detection over the predicted centres of two or more confirmed tracks (two
  // objects close enough to form one cluster) stands for each of them at its predicted box.
  for (size_t d = 0; d < dets.size(); ++d) {
    if (used[d]) continue;
    std::vector<const Track*> covered;
    for (const Track& tr : tracks_)
      if (Reportable(tr) && dets[d].box.Contains(tr.kf.box().center(), o_.merge_slack_m * 0.5)) covered.push_back(&tr);
    if (covered.size() < 2) continue;
    // Two tracks on one object (overlapping predictions) are not two objects: no split.
    bool apart = true;
    for (size_t a = 0; a < covered.size(); ++a)
      for (size_t b = a + 1; b < covered.size(); ++b) apart &= Iou3d(covered[a]->kf.box(), covered[b]->kf.box()) < 0.1;
    // ... and a detection the size of one of them is that one (the other merely close by).
    double largest = 0;
    for (const Track* tr : covered) largest = std::max(largest, tr->kf.box().l * tr->kf.box().w);
    if (!apart || dets[d].box.l * dets[d].box.w < 1.5 * largest) continue;
    used[d] = true;
    for (const Track* tr : covered) {
      Detection part = dets[d];
      part.box = tr->kf.box();
      part.hidden_faces = {};
      part.cls = tr->cls;
      part.roi.reset();
      merged.push_back(part);
    }
  }
  if (merged.empty()) return dets;
  std::vector<Detection> out;
  for (size_t d = 0; d < dets.size(); ++d)
    if (!used[d]) out.push_back(dets[d]);
  out.insert(out.end(), merged.begin(), merged.end());
  return out;
}

std::vector<int> Tracker::Associate(const std::vector<Detection>& dets) const {
  Eigen::MatrixXd cost(dets.size(), tracks_.size());
  for (size_t d = 0; d < dets.size(); ++d)
    for (size_t k = 0; k < tracks_.size(); ++k) {
      const Box3 pred = tracks_[k].kf.box();
      const double iou = Iou3d(dets[d].box, pred);
      const double dist = (dets[d].box.bottom_center - pred.bottom_center).head<2>().norm();
      if (iou > o_.iou_threshold) cost(d, k) = 1.0 - iou;
      else if (dist < o_.gate_distance_m) cost(d, k) = 1.0 + dist / o_.gate_distance_m;
      else cost(d, k) = kForbidden;
    }
  return Hungarian(cost, kForbidden);
}

std::vector<int> Tracker::Update(const std::vector<int>& assoc, const std::vector<BoxMeasurement>& meas,
                                 const std::vector<Detection>& dets) {
  for (Track& tr : tracks_) tr.updated = false;
  std::vector<int> born;
  for (size_t d = 0; d < dets.size(); ++d) {
    if (assoc[d] >= 0) {
      Track& tr = tracks_[static_cast<size_t>(assoc[d])];
      tr.kf.Update(meas[d]);
      tr.updated = true;
      tr.last_update_t = dets[d].t;
      ++tr.hits;
      tr.misses = 0;
    }
  }
  std::vector<Track> survivors;
  for (Track& tr : tracks_) {
    if (!tr.updated) ++tr.misses;
    if (tr.misses <= o_.max_age) survivors.push_back(std::move(tr));
  }
  tracks_ = std::move(survivors);
  for (size_t d = 0; d < dets.size(); ++d) {
    if (assoc[d] >= 0) continue;
    Track tr{.id = next_id_++, .cls = dets[d].cls, .kf = KalmanBox(meas[d], dets[d].t, o_.kalman)};
    tr.last_update_t = dets[d].t;
    born.push_back(static_cast<int>(tracks_.size()));
    tracks_.push_back(std::move(tr));
  }
  return born;
}

}  // namespace lidvel::track
