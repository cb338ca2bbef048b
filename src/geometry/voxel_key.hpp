#pragma once
// The integer cell of a point in a grid of size h, packed in 64 bits for hashing and sorting:
// 21 bits a coordinate, ±1e6 cells (±500 km at 0.5 m).
#include <cmath>
#include <cstdint>

#include "geometry/so3.hpp"

namespace lidvel {

inline uint64_t VoxelKey(const Vec3& p, double h) {
  constexpr int64_t kOffset = 1 << 20;
  const auto q = [&](double x) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(x / h)) + kOffset) & 0x1FFFFF;
  };
  return (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
}

}  // namespace lidvel
