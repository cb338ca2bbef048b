#pragma once
// Per-object state histories (ground truth or tracks) with interpolation in time.
#include <map>
#include <optional>
#include <vector>

#include "geometry/object_state.hpp"

namespace lidvel {

class Trajectories {
 public:
  Trajectories() = default;
  explicit Trajectories(const std::vector<ObjectState>& states);

  // Linear interpolation of position, velocity, size; shortest-arc for the yaw. Empty outside
  // the object's recorded span.
  std::optional<ObjectState> At(int id, double t) const;
  std::vector<int> ids() const;
  bool empty() const { return by_id_.empty(); }

 private:
  std::map<int, std::vector<ObjectState>> by_id_;
};

}  // namespace lidvel
