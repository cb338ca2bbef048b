#include "io/yaml_util.hpp"

#include <cmath>
#include <filesystem>
#include <fmt/format.h>

#include "io/files.hpp"

namespace lidvel::io {

std::string Join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

YAML::Node LoadYamlFile(const std::string& path) {
  CheckRegularFile(path, "", "");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path, fmt::format("line {}, column {}", e.mark.line + 1, e.mark.column + 1), "",
                     "YAML syntax error: " + e.msg);
  }
}

void YamlContext::CheckKeys(const YAML::Node& map, const std::string& path,
                            const std::vector<std::string>& allowed) const {
  if (!map.IsMap()) Fail(path.empty() ? "<root>" : path, "expected a mapping");
  for (const auto& kv : map) {
    if (!kv.first.IsScalar()) Fail(path.empty() ? "<root>" : path, "a key is not a plain name (a list or mapping used as a key)");
    const std::string k = kv.first.as<std::string>();
    bool ok = false;
    for (const std::string& a : allowed) ok |= (a == k);
    if (!ok) {
      std::string list;
      for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
      Fail(Join(path, k), "unknown key (allowed here: " + list + ")");
    }
  }
}

YAML::Node YamlContext::Map(const YAML::Node& parent, const std::string& key, const std::string& path,
                            bool required) const {
  const YAML::Node n = parent[key];
  if (!n || n.IsNull()) {
    if (required) Fail(Join(path, key), "missing required key");
    return YAML::Node();
  }
  if (!n.IsMap()) Fail(Join(path, key), "expected a mapping");
  return n;
}

double YamlContext::Number(const YAML::Node& map, const std::string& key, const std::string& path, double fallback,
                           bool required, double lo, double hi) const {
  const YAML::Node n = map[key];
  const std::string name = Join(path, key);
  if (!n || n.IsNull()) {
    if (required) Fail(name, "missing required key");
    return fallback;
  }
  double v = 0;
  try {
    if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "not a scalar");
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    Fail(name, "expected a number");
  }
  if (!std::isfinite(v)) Fail(name, "must be finite");
  if (v < lo) Fail(name, fmt::format("{} is below the minimum {}", v, lo));
  if (v > hi) Fail(name, fmt::format("{} is above the maximum {}", v, hi));
  return v;
}

long YamlContext::Integer(const YAML::Node& map, const std::string& key, const std::string& path, long fallback,
                          bool required, long lo, long hi) const {
  const YAML::Node n = map[key];
  const std::string name = Join(path, key);
  if (!n || n.IsNull()) {
    if (required) Fail(name, "missing required key");
    return fallback;
  }
  long v = 0;
  try {
    if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "not a scalar");
    v = n.as<long>();
  } catch (const YAML::Exception&) {
    Fail(name, "expected an integer");
  }
  if (v < lo) Fail(name, fmt::format("{} is below the minimum {}", v, lo));
  if (v > hi) Fail(name, fmt::format("{} is above the maximum {}", v, hi));
  return v;
}

std::string YamlContext::Text(const YAML::Node& map, const std::string& key, const std::string& path,
                              const std::string& fallback, bool required) const {
  const YAML::Node n = map[key];
  if (!n || n.IsNull()) {
    if (required) Fail(Join(path, key), "missing required key");
    return fallback;
  }
  if (!n.IsScalar()) Fail(Join(path, key), "expected a string");
  return n.as<std::string>();
}

std::vector<double> YamlContext::Numbers(const YAML::Node& map, const std::string& key, const std::string& path,
                                         size_t count, bool required) const {
  const YAML::Node n = map[key];
  const std::string name = Join(path, key);
  if (!n || n.IsNull()) {
    if (required) Fail(name, "missing required key");
    return {};
  }
  if (!n.IsSequence() || n.size() != count) Fail(name, fmt::format("expected a list of {} numbers", count));
  std::vector<double> out;
  for (size_t i = 0; i < count; ++i) {
    try {
      out.push_back(n[i].as<double>());
    } catch (const YAML::Exception&) {
      Fail(fmt::format("{}[{}]", name, i), "expected a number");
    }
    if (!std::isfinite(out.back())) Fail(fmt::format("{}[{}]", name, i), "must be finite");
  }
  return out;
}

Vec3 YamlContext::Vector3(const YAML::Node& map, const std::string& key, const std::string& path,
                          const Vec3& fallback, bool required) const {
  const auto v = Numbers(map, key, path, 3, required);
  return v.empty() ? fallback : Vec3(v[0], v[1], v[2]);
}

// dataset.yaml prints its 4×4s with 9 significant digits (~1e-9); a rotation block further than
// this from orthonormal was not written as one (a scale, a shear, a typo), and is refused rather
// than re-orthonormalised into some other rotation.
constexpr double kRigidTolerance = 1e-6;

Iso3 RigidPose(const YamlContext& y, const std::vector<double>& m, const std::string& key) {
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[4 * r + c];
  const Mat3 R = M.block<3, 3>(0, 0);
  const double det = R.determinant();
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kRigidTolerance)
    y.Fail(key, "last row must be 0 0 0 1");
  const double ortho = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (det < 0) y.Fail(key, fmt::format("rotation block is a mirror (determinant {:.6g}): not a rigid motion", det));
  if (ortho > kRigidTolerance)
    y.Fail(key, fmt::format("rotation block is not orthonormal (|RᵀR − I| = {:.3g}, determinant {:.6g}): not a rigid motion", ortho, det));
  return PoseFromRowMajor(m.data());
}

CameraIntrinsics ReadCameraIntrinsics(const YamlContext& y, const YAML::Node& c) {
  y.CheckKeys(c, "camera", {"width", "height", "fx", "fy", "cx", "cy"});
  CameraIntrinsics K;
  K.width = static_cast<int>(y.Integer(c, "width", "camera", 0, true, 1, 100000));
  K.height = static_cast<int>(y.Integer(c, "height", "camera", 0, true, 1, 100000));
  K.fx = y.Number(c, "fx", "camera", 0, true, 1e-6);
  K.fy = y.Number(c, "fy", "camera", 0, true, 1e-6);
  K.cx = y.Number(c, "cx", "camera", 0, true);
  K.cy = y.Number(c, "cy", "camera", 0, true);
  return K;
}

}  // namespace lidvel::io
