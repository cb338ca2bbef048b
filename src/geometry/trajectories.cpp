#include "geometry/trajectories.hpp"

#include <algorithm>

namespace lidvel {

// A query this close outside the recorded span (rounding of printed times) is inside it.
constexpr double kSpanSlack_s = 1e-6;

Trajectories::Trajectories(const std::vector<ObjectState>& states) {
  for (const ObjectState& s : states) by_id_[s.id].push_back(s);
  for (auto& [id, v] : by_id_)
    std::stable_sort(v.begin(), v.end(), [](const ObjectState& a, const ObjectState& b) { return a.t < b.t; });
}

std::vector<int> Trajectories::ids() const {
  std::vector<int> out;
  for (const auto& [id, v] : by_id_) out.push_back(id);
  return out;
}

std::optional<ObjectState> Trajectories::At(int id, double t) const {
  const auto it = by_id_.find(id);
  if (it == by_id_.end() || it->second.empty()) return std::nullopt;
  const auto& v = it->second;
  if (t < v.front().t - kSpanSlack_s || t > v.back().t + kSpanSlack_s) return std::nullopt;
  auto hi = std::lower_bound(v.begin(), v.end(), t, [](const ObjectState& s, double x) { return s.t < x; });
  if (hi == v.begin()) return v.front();
  if (hi == v.end()) return v.back();
  const ObjectState& a = *(hi - 1);
  const ObjectState& b = *hi;
  const double s = (t - a.t) / (b.t - a.t);
  ObjectState o = a;
  o.t = t;
  o.box.bottom_center = (1 - s) * a.box.bottom_center + s * b.box.bottom_center;
  o.box.yaw = WrapAngle(a.box.yaw + s * WrapAngle(b.box.yaw - a.box.yaw));
  o.box.l = (1 - s) * a.box.l + s * b.box.l;
  o.box.w = (1 - s) * a.box.w + s * b.box.w;
  o.box.h = (1 - s) * a.box.h + s * b.box.h;
  o.velocity = (1 - s) * a.velocity + s * b.velocity;
  o.yaw_rate = (1 - s) * a.yaw_rate + s * b.yaw_rate;
  return o;
}

}  // namespace lidvel
