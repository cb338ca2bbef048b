#pragma once
// Strict YAML access: every read names the file and the key path, so "crossing.yaml: key
// 'lidar.range_noise_m': -0.1 is below the minimum 0" instead of a bare yaml-cpp exception.
#include <limits>
#include <string>
#include <vector>
#include <yaml-cpp/yaml.h>

#include "common/error.hpp"
#include "geometry/point_cloud.hpp"
#include "geometry/so3.hpp"

namespace lidvel::io {

class YamlContext {
 public:
  YamlContext(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw InputError(file_, "", key, what);
  }
  // Unknown keys are errors: a typo must not silently fall back to a default.
  void CheckKeys(const YAML::Node& map, const std::string& path, const std::vector<std::string>& allowed) const;
  // The mapping under `key`; a Null node (test with IsMap()) when it is absent and not required.
  YAML::Node Map(const YAML::Node& parent, const std::string& key, const std::string& path, bool required) const;
  double Number(const YAML::Node& map, const std::string& key, const std::string& path, double fallback,
                bool required = false, double lo = -std::numeric_limits<double>::infinity(),
                double hi = std::numeric_limits<double>::infinity()) const;
  long Integer(const YAML::Node& map, const std::string& key, const std::string& path, long fallback,
               bool required = false, long lo = std::numeric_limits<long>::min(),
               long hi = std::numeric_limits<long>::max()) const;
  std::string Text(const YAML::Node& map, const std::string& key, const std::string& path,
                   const std::string& fallback, bool required = false) const;
  std::vector<double> Numbers(const YAML::Node& map, const std::string& key, const std::string& path,
                              size_t count, bool required = false) const;
  Vec3 Vector3(const YAML::Node& map, const std::string& key, const std::string& path, const Vec3& fallback,
               bool required = false) const;

 private:
  std::string file_;
};

std::string Join(const std::string& path, const std::string& key);
YAML::Node LoadYamlFile(const std::string& path);   // InputError on missing file or syntax error

// A sensor mount from 16 row-major numbers: an InputError naming `key` unless it is a rigid
// motion (orthonormal rotation block with determinant +1, last row 0 0 0 1). Shared by
// dataset.yaml and a bag's --calib file.
Iso3 RigidPose(const YamlContext& y, const std::vector<double>& m, const std::string& key);
// A `camera:` mapping {width, height, fx, fy, cx, cy}, strictly checked.
CameraIntrinsics ReadCameraIntrinsics(const YamlContext& y, const YAML::Node& camera);

}  // namespace lidvel::io
