#include "io/published_layout.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/files.hpp"
#include "io/pcd.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

struct NamedTime {
  fs::path path;
  int64_t ns = 0;
};

// The entries of `dir` whose stem is a time — files with one of `extensions`, or directories when
// none are given — in time order; others are left out.
std::vector<NamedTime> TimedEntries(const fs::path& dir, const std::vector<std::string>& extensions = {}) {
  std::vector<NamedTime> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const bool want = extensions.empty() ? e.is_directory()
                                         : std::find(extensions.begin(), extensions.end(), e.path().extension().string()) != extensions.end();
    int64_t ns = 0;
    if (want && ParseNameTime(extensions.empty() ? e.path().filename().string() : e.path().stem().string(), &ns)) out.push_back({e.path(), ns});
  }
  std::sort(out.begin(), out.end(), [](const NamedTime& a, const NamedTime& b) { return a.ns < b.ns; });
  return out;
}

class PublishedSource : public FrameSource {
 public:
  explicit PublishedSource(const fs::path& dir) : dir_(dir) {
    ReadFrames();
    ReadConfig();
    ReadPoses();
    ReadImages();
    ReadDetections();
  }
  size_t size() const override { return frames_.size(); }
  const pipeline::SensorRig& rig() const override { return rig_; }
  const PoseStream& poses() const override { return poses_; }
  double frame_rate_hz() const override { return 1.0 / period_; }
  int64_t time_origin_ns() const override { return origin_ns_; }
  std::pair<double, double> Span(size_t k) const override { return {Rel(frames_[k].ns), Rel(frames_[k].ns) + period_}; }
  const InputBoxes* boxes() const override { return &boxes_; }

  SourceFrame Load(size_t k, bool with_image) override {
    const NamedTime& f = frames_[k];
    SourceFrame s;
    s.frame = static_cast<int>(k);
    const std::string where = "frame " + std::to_string(k);
    s.where = f.path.string() + ": " + where;
    const std::vector<NamedTime> files = TimedEntries(f.path, {".pcd"});
    if (files.empty()) throw InputError(f.path.string(), where, "pcd", "no PCD named by its 19-digit nanosecond time");
    // Point i of a file of N points: (file time − frame time) + i · period / N (the authors' rule);
    // the frame spans the earliest to the latest of these times.
    struct File {
      std::vector<PcdColumn> cols;
      const PcdColumn *x, *y, *z;
      double offset;
    };
    std::vector<File> read;
    double t_min = 0, t_max = 0;
    for (const NamedTime& file : files) {
      CheckRegularFile(file.path, where, "pcd");
      File r{ReadPcd(file.path.string()), nullptr, nullptr, nullptr, static_cast<double>(file.ns - f.ns) * 1e-9};
      r.x = FindColumn(r.cols, "x"), r.y = FindColumn(r.cols, "y"), r.z = FindColumn(r.cols, "z");
      if (!r.x || !r.y || !r.z) throw InputError(file.path.string(), where, "FIELDS", "needs x, y and z");
      if (std::abs(r.offset) > period_) throw InputError(file.path.string(), where, "name", fmt::format("{:.6f} s from the frame's time", r.offset));
      const size_t n = r.x->values.size();
      if (n > 0) {
        t_min = std::min(t_min, r.offset);
        t_max = std::max(t_max, r.offset + static_cast<double>(n - 1) * period_ / static_cast<double>(n));
      }
      read.push_back(std::move(r));
    }
    s.t0 = Rel(f.ns) + t_min;
    s.t1 = Rel(f.ns) + std::max(t_max, t_min + 1e-6);
    uint32_t i = 0;   // the point's position in the frame's concatenated files
    for (const File& r : read) {
      const size_t n = r.x->values.size();
      for (size_t j = 0; j < n; ++j, ++i) {
        const Vec3 p(r.x->values[j], r.y->values[j], r.z->values[j]);
        if (p.allFinite())
          KeepPoint(s.cloud, s.index, i, p, 0.0f, r.offset + static_cast<double>(j) * period_ / static_cast<double>(n) - t_min, 0);
      }
    }
    if (s.cloud.empty()) throw InputError(f.path.string(), where, "pcd", "no finite point");
    if (with_image && rig_.camera) LoadImage(k, s);
    return s;
  }

  nlohmann::ordered_json Describe() const override {
    nlohmann::ordered_json j = {{"kind", "published_layout"}, {"directory", fs::absolute(dir_).string()}};
    j["point_time"] = {{"source", "uniform over each lidar file in file order (the authors' reconstruction)"},
                       {"warning", "an approximation: the files store no point time; velocities and corrections inherit its error"}};
    j["frames_without_pose"] = frames_without_pose_;
    j["images"] = images_.size();
    j["lidars_in_config"] = lidars_in_config_;
    j["detections"] = {{"frames_3d", boxes_.boxes.size()}, {"frames_2d", boxes_.boxes_2d.size()}, {"bad_frames", boxes_.bad_frames.size()}};
    return j;
  }

 private:
  double Rel(int64_t ns) const { return static_cast<double>(ns - origin_ns_) * 1e-9; }

  void ReadFrames() {
    frames_ = TimedEntries(dir_ / "pcd");
    if (frames_.empty()) throw InputError((dir_ / "pcd").string(), "", "pcd", "no frame folder named SSSSSSSSSS_NNNNNNNNN");
    origin_ns_ = frames_.front().ns;
    std::vector<double> d;
    for (size_t i = 1; i < frames_.size(); ++i) d.push_back(static_cast<double>(frames_[i].ns - frames_[i - 1].ns) * 1e-9);
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
      period_ = d[d.size() / 2];
    }
    if (!(period_ > 1e-3 && period_ < 10)) throw InputError((dir_ / "pcd").string(), "", "pcd", fmt::format("frame period {:.6f} s", period_));
  }

  void ReadConfig() {
    const std::string path = (dir_ / "config.yaml").string();
    const YAML::Node c = LoadYamlFile(path);
    const YamlContext y(path);
    const std::vector<double> K = y.Numbers(c, "camera_intrinsic", "", 9, true);
    const Iso3 T_C_L = RigidPose(y, y.Numbers(c, "camera_extrinsic", "", 16, true), "camera_extrinsic");
    rig_.T_B_L = RigidPose(y, y.Numbers(c, "lidar_to_apx_extrinsic", "", 16, true), "lidar_to_apx_extrinsic");
    rig_.T_B_C = rig_.T_B_L * T_C_L.inverse();
    if (c["lidar_lidar_extrinsic"]) lidars_in_config_ = static_cast<int>(y.Numbers(c, "lidar_lidar_extrinsic", "", 36, true).size() / 6);
    CameraIntrinsics cam;
    cam.width = static_cast<int>(y.Integer(c, "imageCols", "", 0, true, 1, 100000));
    cam.height = static_cast<int>(y.Integer(c, "imageRows", "", 0, true, 1, 100000));
    cam.fx = K[0];
    cam.fy = K[4];
    cam.cx = K[2];
    cam.cy = K[5];
    if (!(cam.fx > 0 && cam.fy > 0)) y.Fail("camera_intrinsic", "focal lengths must be positive");
    camera_ = cam;
  }

  void ReadPoses() {
    const std::string path = (dir_ / "global_pose.yaml").string();
    const YAML::Node root = LoadYamlFile(path);
    const YamlContext y(path);
    if (!root.IsMap()) y.Fail("<root>", "expected frame-folder names mapped to 16 numbers");
    std::vector<StampedPose> samples;
    for (const NamedTime& f : frames_) {
      const std::string key = f.path.filename().string();
      if (!root[key]) {
        ++frames_without_pose_;
        continue;
      }
      samples.push_back({Rel(f.ns), RigidPose(y, y.Numbers(root, key, "", 16, true), key)});
    }
    if (samples.size() < 2) y.Fail("<root>", fmt::format("{} frame folders have a pose; at least two are needed", samples.size()));
    // One pose per frame time: the last frame ends up to two periods after it (a lidar file named
    // up to a period late, spanning a period).
    poses_ = PoseStream(ExtrapolateEnds(std::move(samples), 0.5 * period_, 2.1 * period_));
  }

  void ReadImages() {
    images_ = TimedEntries(dir_ / "rgb_img", {".png", ".jpg", ".jpeg", ".bmp"});
    if (!images_.empty()) rig_.camera = camera_;
  }

  // The image nearest the frame's time, within half a period.
  const NamedTime* ImageFor(size_t k) const {
    const int64_t t = frames_[k].ns;
    const NamedTime* best = nullptr;
    int64_t best_d = static_cast<int64_t>(0.5 * period_ * 1e9);
    for (const NamedTime& im : images_)
      if (std::llabs(im.ns - t) <= best_d) best_d = std::llabs(im.ns - t), best = &im;
    return best;
  }

  void LoadImage(size_t k, SourceFrame& s) const {
    const NamedTime* im = ImageFor(k);
    if (!im) return;
    try {
      s.image = ReadImageFile(im->path.string(), "frame " + std::to_string(k), &*camera_);
      s.image_t = Rel(im->ns);
    } catch (const InputError& e) {
      spdlog::warn("frame {}: camera image not used: {}", k, e.what());
    }
  }

  void ReadDetections() {
    std::vector<std::pair<int, double>> frame_t;   // absolute seconds: the files are named by absolute times
    for (size_t k = 0; k < frames_.size(); ++k) frame_t.emplace_back(static_cast<int>(k), static_cast<double>(frames_[k].ns) * 1e-9);
    if (fs::is_directory(dir_ / "detection_3d")) boxes_.boxes = ReadDetectionDirectory(dir_ / "detection_3d", frame_t, period_, &boxes_.bad_frames);
    if (fs::is_directory(dir_ / "detection_2d")) {
      Detection2dDirectory d = ReadDetection2dDirectory(dir_ / "detection_2d", frame_t, period_);
      boxes_.boxes_2d = std::move(d.boxes);
      boxes_.bad_frames.insert(d.bad_frames.begin(), d.bad_frames.end());
    }
  }

  fs::path dir_;
  std::vector<NamedTime> frames_, images_;
  int64_t origin_ns_ = 0;
  double period_ = 0.1;
  pipeline::SensorRig rig_;
  std::optional<CameraIntrinsics> camera_;
  PoseStream poses_;
  InputBoxes boxes_;
  int frames_without_pose_ = 0, lidars_in_config_ = 0;
};

}  // namespace

bool ParseNameTime(const std::string& stem, int64_t* ns) {
  const auto digits = [&](size_t a, size_t n) {
    return stem.size() >= a + n && std::all_of(stem.begin() + static_cast<long>(a), stem.begin() + static_cast<long>(a + n), ::isdigit);
  };
  // Times past int64 nanoseconds (year 2262) are not times: refused before any arithmetic.
  if (stem.size() == 19 && digits(0, 19)) {
    if (stem > "9223372036854775807") return false;
    *ns = std::stoll(stem);
    return true;
  }
  if (stem.size() == 20 && digits(0, 10) && !std::isdigit(static_cast<unsigned char>(stem[10])) && digits(11, 9)) {
    const int64_t s = std::stoll(stem.substr(0, 10));
    if (s > 9223372035) return false;
    *ns = s * 1000000000LL + std::stoll(stem.substr(11, 9));
    return true;
  }
  return false;
}

bool IsPublishedLayout(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(fs::path(path) / "pcd", ec) && fs::exists(fs::path(path) / "global_pose.yaml", ec);
}

std::unique_ptr<FrameSource> OpenPublishedLayout(const std::string& dir) { return std::make_unique<PublishedSource>(dir); }

}  // namespace lidvel::io
