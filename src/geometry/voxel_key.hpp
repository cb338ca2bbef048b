#pragma once
// The integer cell of a point in a grid of size h, packed in 64 bits for hashing and sorting:
// 21 bits a coordinate, ±1e6 cells (±500 km at 0.5 m).
#include <cmath>
#include <cstdint>

#include "geometry/so3.hpp"

namespace lidvel {

// The key of the integer cell (ix, iy, iz).
inline uint64_t VoxelKey(int64_t ix, int64_t iy, int64_t iz) {
  constexpr int64_t kOffset = 1 << 20;
  const auto q = [](int64_t i) { return static_cast<uint64_t>(i + kOffset) & 0x1FFFFF; };
  return (q(ix) << 42) | (q(iy) << 21) | q(iz);
}

inline uint64_t VoxelKey(const Vec3& p, double h) {
  const auto c = [&](double x) { return static_cast<int64_t>(std::floor(x / h)); };
  return VoxelKey(c(p.x()), c(p.y()), c(p.z()));
}

}  // namespace lidvel
