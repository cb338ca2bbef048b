#include "io/detections_yaml.hpp"

#include <fmt/format.h>

#include "common/error.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

std::vector<detect::CornerBox> ReadDetection3dYaml(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlContext y(path);
  if (!root.IsMap()) y.Fail("<root>", "expected a mapping with ob_num and ob1, ob2, ...");
  const long n = y.Integer(root, "ob_num", "", 0, true, 0, 10000);
  std::vector<detect::CornerBox> out;
  for (long k = 1; k <= n; ++k) {
    const std::string key = "ob" + std::to_string(k);
    const YAML::Node ob = y.Map(root, key, "", true);
    y.CheckKeys(ob, key, {"class", "confidence", "points"});
    detect::CornerBox b;
    b.cls = y.Text(ob, "class", key, "car");
    b.score = y.Number(ob, "confidence", key, 1.0, false, 0, 1);
    const auto p = y.Numbers(ob, "points", key, 24, true);
    for (int i = 0; i < 8; ++i) b.corners[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    out.push_back(b);
  }
  return out;
}

std::string Detection3dYaml(const std::vector<detect::CornerBox>& boxes) {
  std::string s = fmt::format("ob_num: {}\n", boxes.size());
  for (size_t k = 0; k < boxes.size(); ++k) {
    s += fmt::format("ob{}:\n  class: {}\n  confidence: {:.4f}\n  points: [", k + 1, boxes[k].cls, boxes[k].score);
    for (int i = 0; i < 8; ++i)
      s += fmt::format("{}{:.4f}, {:.4f}, {:.4f}", i ? ", " : "", boxes[k].corners[i].x(), boxes[k].corners[i].y(),
                       boxes[k].corners[i].z());
    s += "]\n";
  }
  return s;
}

std::map<int, std::vector<detect::CornerBox>> ReadDetectionDirectory(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir))
    throw InputError(dir.string(), "", "detections", "the file detector needs this directory (one NNNNNN.yaml per frame)");
  std::map<int, std::vector<detect::CornerBox>> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    int frame = 0;
    try {
      size_t used = 0;
      frame = std::stoi(e.path().stem().string(), &used);
      if (used != e.path().stem().string().size()) throw std::invalid_argument("name");
    } catch (const std::exception&) {
      throw InputError(e.path().string(), "", "", "expected a file named by its frame index, e.g. 000042.yaml");
    }
    out[frame] = ReadDetection3dYaml(e.path().string());
  }
  return out;
}

}  // namespace lidvel::io
