#include "track/tracker.hpp"

#include "track/hungarian.hpp"

namespace lidvel::track {

// Costs: 1 − IoU for overlapping pairs (in [0, 1)), 1 + d/gate for pairs that only pass the centre
// gate (so overlap always wins), forbidden beyond.
constexpr double kForbidden = 1e6;

void Tracker::Predict(double t) {
  for (Track& tr : tracks_) tr.kf.Predict(t);
}

std::vector<int> Tracker::Associate(const std::vector<detect::Detection>& dets) const {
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
                                 const std::vector<detect::Detection>& dets) {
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
    Track tr{next_id_++, dets[d].cls, KalmanBox(meas[d], dets[d].t, o_.kalman)};
    tr.last_update_t = dets[d].t;
    born.push_back(static_cast<int>(tracks_.size()));
    tracks_.push_back(std::move(tr));
  }
  return born;
}

}  // namespace lidvel::track
