#pragma once
// One lidar frame as structure-of-arrays: the estimators run over positions and times only.
#include <cstdint>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel {

struct PointCloud {
  std::vector<Vec3> xyz;          // lidar frame as read; world frame after ego undistortion
  std::vector<float> intensity;
  std::vector<double> t;          // seconds since the frame start t0
  std::vector<uint8_t> line;      // laser index

  size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  void reserve(size_t n) { xyz.reserve(n); intensity.reserve(n); t.reserve(n); line.reserve(n); }
  void push_back(const Vec3& p, float i, double ti, uint8_t l) {
    xyz.push_back(p); intensity.push_back(i); t.push_back(ti); line.push_back(l);
  }
};

// The camera intrinsics (pinhole, no distortion: the published dataset's images are rectified).
struct CameraIntrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

}  // namespace lidvel
