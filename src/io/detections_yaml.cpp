#include "io/detections_yaml.hpp"

#include <algorithm>
#include <cctype>
#include <fmt/format.h>

#include "common/error.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

// The published layout's objects: ob_num, then ob1 … obN, each a mapping with exactly `keys`;
// read(y, node, "obK") makes one object of each. With `last_may_be_missing`, ob_num may count one
// more than the file holds: the published detection_2d files do (the authors' reader takes
// ob_num − 1 objects).
template <typename T, typename Read>
std::vector<T> ReadObjects(const std::string& path, const std::vector<std::string>& keys, Read read, bool last_may_be_missing = false) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlContext y(path);
  if (!root.IsMap()) y.Fail("<root>", "expected a mapping with ob_num and ob1, ob2, ...");
  const long n = y.Integer(root, "ob_num", "", 0, true, 0, 10000);
  std::vector<T> out;
  for (long k = 1; k <= n; ++k) {
    const std::string key = "ob" + std::to_string(k);
    if (last_may_be_missing && k == n && !root[key]) break;
    const YAML::Node ob = y.Map(root, key, "", true);
    y.CheckKeys(ob, key, keys);
    out.push_back(read(y, ob, key));
  }
  return out;
}

}  // namespace

std::vector<detect::CornerBox> ReadDetection3dYaml(const std::string& path) {
  return ReadObjects<detect::CornerBox>(path, {"class", "confidence", "points"},
                                        [](const YamlContext& y, const YAML::Node& ob, const std::string& key) {
                                          detect::CornerBox b;
                                          b.cls = y.Text(ob, "class", key, "car");
                                          b.score = y.Number(ob, "confidence", key, 1.0, false, 0, 1);
                                          const auto p = y.Numbers(ob, "points", key, 24, true);
                                          for (int i = 0; i < 8; ++i) b.corners[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
                                          return b;
                                        });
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

std::map<int, std::vector<detect::CornerBox>> ReadDetectionDirectory(const std::filesystem::path& dir,
                                                                     const std::vector<std::pair<int, double>>& frame_t0,
                                                                     double period, std::map<int, std::string>* bad_frames) {
  if (!std::filesystem::is_directory(dir))
    throw InputError(dir.string(), "", "detections", "the file detector needs this directory (one NNNNNN.yaml per frame)");
  std::map<int, std::vector<detect::CornerBox>> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    if (const std::optional<int> frame = DetectionFileFrame(e.path(), frame_t0, period)) {
      try {
        out[*frame] = ReadDetection3dYaml(e.path().string());
      } catch (const InputError& err) {
        if (!bad_frames) throw;
        (*bad_frames)[*frame] = err.what();
      }
    }
  }
  return out;
}

std::vector<detect::Box2D> ReadDetection2dYaml(const std::string& path) {
  return ReadObjects<detect::Box2D>(
      path, {"object_name", "confidence_score", "bbox_x1", "bbox_x2", "bbox_y1", "bbox_y2"},
      [](const YamlContext& y, const YAML::Node& ob, const std::string& key) {
        detect::Box2D b;
        b.cls = detect::CanonicalClass(y.Text(ob, "object_name", key, "car"));
        b.score = y.Number(ob, "confidence_score", key, 1.0, false, 0, 1);
        b.x1 = y.Number(ob, "bbox_x1", key, 0, true);
        b.x2 = y.Number(ob, "bbox_x2", key, 0, true);
        b.y1 = y.Number(ob, "bbox_y1", key, 0, true);
        b.y2 = y.Number(ob, "bbox_y2", key, 0, true);
        if (!(b.x2 > b.x1)) y.Fail(key + ".bbox_x2", fmt::format("bbox_x2 {} is not right of bbox_x1 {}", b.x2, b.x1));
        if (!(b.y2 > b.y1)) y.Fail(key + ".bbox_y2", fmt::format("bbox_y2 {} is not below bbox_y1 {}", b.y2, b.y1));
        return b;
      },
      true);
}

std::string Detection2dYaml(const std::vector<detect::Box2D>& boxes) {
  std::string s = fmt::format("ob_num: {}\n", boxes.size());
  for (size_t k = 0; k < boxes.size(); ++k)
    s += fmt::format("ob{}:\n  object_name: {}\n  confidence_score: {:.4f}\n  bbox_x1: {:.2f}\n  bbox_x2: {:.2f}\n"
                     "  bbox_y1: {:.2f}\n  bbox_y2: {:.2f}\n",
                     k + 1, boxes[k].cls, boxes[k].score, boxes[k].x1, boxes[k].x2, boxes[k].y1, boxes[k].y2);
  return s;
}

std::optional<int> DetectionFileFrame(const std::filesystem::path& file, const std::vector<std::pair<int, double>>& frame_t0,
                                      double period) {
  const std::string stem = file.stem().string();
  auto digits = [&](size_t a, size_t n) {
    return stem.size() >= a + n && std::all_of(stem.begin() + static_cast<long>(a), stem.begin() + static_cast<long>(a + n), ::isdigit);
  };
  if (!stem.empty() && stem.size() <= 9 && digits(0, stem.size())) return std::stoi(stem);
  if (stem.size() == 20 && digits(0, 10) && digits(11, 9)) {
    const double t = std::stod(stem.substr(0, 10)) + 1e-9 * std::stod(stem.substr(11, 9));
    std::optional<int> best;
    double best_dt = 0.5 * period;
    for (const auto& [frame, t0] : frame_t0)
      if (std::abs(t0 - t) <= best_dt) best_dt = std::abs(t0 - t), best = frame;
    return best;
  }
  throw InputError(file.string(), "", "", "expected a file named by its frame index (000042.yaml) or image time (1620000000.123456789.yaml)");
}

Detection2dDirectory ReadDetection2dDirectory(const std::filesystem::path& dir, const std::vector<std::pair<int, double>>& frame_t0,
                                              double period) {
  if (!std::filesystem::is_directory(dir))
    throw InputError(dir.string(), "", "detections_2d", "2D detections from file need this directory (one YAML per frame or image)");
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".yaml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  Detection2dDirectory out;
  for (const auto& f : files) {
    const std::optional<int> frame = DetectionFileFrame(f, frame_t0, period);
    if (!frame) {
      ++out.unmatched_files;
      continue;
    }
    std::vector<detect::Box2D> boxes;
    try {
      boxes = ReadDetection2dYaml(f.string());
    } catch (const InputError& err) {
      out.bad_frames[*frame] = err.what();
      continue;
    }
    auto& dst = out.boxes[*frame];
    dst.insert(dst.end(), boxes.begin(), boxes.end());
  }
  return out;
}

}  // namespace lidvel::io
