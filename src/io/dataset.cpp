#include "io/dataset.hpp"

#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "common/error.hpp"
#include "io/csv.hpp"
#include "io/files.hpp"
#include "io/pcd.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

// Point times are float32 in the files: 0.1 s carries ~7e-9 s of rounding. A time this far past
// the frame end is still an error; anything closer is rounding.
constexpr double kFrameTimeSlack_s = 1e-6;

std::string MatrixLine(const Iso3& T) {
  double m[16];
  PoseToRowMajor(T, m);
  std::string s = "[";
  for (int i = 0; i < 16; ++i) s += fmt::format("{}{:.9g}", i ? ", " : "", m[i]);
  return s + "]";
}

}  // namespace

std::string FrameName(int frame) { return fmt::format("{:06d}", frame); }

std::string PosesCsv(const std::vector<StampedPose>& poses) {
  std::string out = "t,x,y,z,qw,qx,qy,qz\n";
  for (const StampedPose& p : poses) {
    Eigen::Quaterniond q(p.T.linear());
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Vec3 x = p.T.translation();
    out += fmt::format("{:.9f},{:.6f},{:.6f},{:.6f},{:.9f},{:.9f},{:.9f},{:.9f}\n", p.t, x.x(), x.y(), x.z(), q.w(),
                       q.x(), q.y(), q.z());
  }
  return out;
}

std::vector<StampedPose> ReadPosesCsv(const std::string& path) {
  CsvReader csv(path, {"t", "x", "y", "z", "qw", "qx", "qy", "qz"});
  std::vector<StampedPose> out;
  while (csv.Next()) {
    StampedPose p;
    p.t = csv.Number("t");
    Eigen::Quaterniond q(csv.Number("qw"), csv.Number("qx"), csv.Number("qy"), csv.Number("qz"));
    if (std::abs(q.norm() - 1.0) > 1e-3)
      throw InputError(path, csv.Where(), "qw", fmt::format("quaternion norm {:.6f} is not 1", q.norm()));
    p.T = MakePose(Vec3(csv.Number("x"), csv.Number("y"), csv.Number("z")), q.normalized().toRotationMatrix());
    if (!out.empty() && !(p.t > out.back().t))
      throw InputError(path, csv.Where(), "t", fmt::format("time {:.9f} is not after the previous row's {:.9f}", p.t, out.back().t));
    out.push_back(p);
  }
  if (out.empty()) throw InputError(path, "", "", "no poses");
  return out;
}

namespace {
// Plausibility bounds of imu.csv: a vehicle turns far below 35 rad/s (2000 °/s, the BMI088's
// largest range) and feels far below 16 g (its accelerometer's); a rate in °/s or a force in g
// mislabelled as SI shows up as a dead-still or a ~10× off reading, not as these.
constexpr double kMaxImuRate_rps = 35.0;
constexpr double kMaxImuForce_mps2 = 160.0;
}  // namespace

std::string ImuCsv(const std::vector<odometry::ImuSample>& imu) {
  std::string out = "t,wx,wy,wz,ax,ay,az\n";
  for (const auto& s : imu)
    out += fmt::format("{:.9f},{:.9f},{:.9f},{:.9f},{:.6f},{:.6f},{:.6f}\n", s.t, s.gyro.x(), s.gyro.y(), s.gyro.z(), s.accel.x(),
                       s.accel.y(), s.accel.z());
  return out;
}

std::vector<odometry::ImuSample> ReadImuCsv(const std::string& path) {
  CsvReader csv(path, {"t", "wx", "wy", "wz", "ax", "ay", "az"});
  std::vector<odometry::ImuSample> out;
  while (csv.Next()) {
    odometry::ImuSample s;
    s.t = csv.Number("t");
    s.gyro = Vec3(csv.Number("wx"), csv.Number("wy"), csv.Number("wz"));
    s.accel = Vec3(csv.Number("ax"), csv.Number("ay"), csv.Number("az"));
    for (int k = 0; k < 3; ++k) {
      const char* w[3] = {"wx", "wy", "wz"};
      const char* a[3] = {"ax", "ay", "az"};
      if (std::abs(s.gyro[k]) > kMaxImuRate_rps)
        throw InputError(path, csv.Where(), w[k], fmt::format("angular rate {:.6g} rad/s is beyond ±{} rad/s (degrees instead of radians?)", s.gyro[k], kMaxImuRate_rps));
      if (std::abs(s.accel[k]) > kMaxImuForce_mps2)
        throw InputError(path, csv.Where(), a[k], fmt::format("acceleration {:.6g} m/s² is beyond ±{} m/s²", s.accel[k], kMaxImuForce_mps2));
    }
    if (!out.empty() && !(s.t > out.back().t))
      throw InputError(path, csv.Where(), "t", fmt::format("time {:.9f} is not after the previous row's {:.9f}", s.t, out.back().t));
    out.push_back(s);
  }
  if (out.size() < 2) throw InputError(path, "", "", "fewer than two IMU samples");
  return out;
}

Box3 ReadBoxColumns(const CsvReader& csv) {
  Box3 b;
  b.bottom_center = Vec3(csv.Number("x"), csv.Number("y"), csv.Number("z"));
  b.yaw = csv.Number("yaw");
  b.l = csv.Number("l");
  b.w = csv.Number("w");
  b.h = csv.Number("h");
  return b;
}

std::vector<ObjectState> ReadObjectsCsv(const std::string& path) {
  CsvReader csv(path, {"t", "id", "class", "x", "y", "z", "yaw", "l", "w", "h", "vx", "vy", "vz", "yaw_rate"});
  std::vector<ObjectState> out;
  while (csv.Next()) {
    ObjectState o;
    o.t = csv.Number("t");
    o.id = static_cast<int>(csv.Integer("id"));
    o.cls = csv.Text("class");
    o.box = ReadBoxColumns(csv);
    o.velocity = Vec3(csv.Number("vx"), csv.Number("vy"), csv.Number("vz"));
    o.yaw_rate = csv.Number("yaw_rate");
    out.push_back(o);
  }
  return out;
}

DatasetInfo ReadDatasetInfo(const YAML::Node& root, const std::string& yaml_path) {
  const YamlContext y(yaml_path);
  DatasetInfo info;
  y.CheckKeys(root, "", {"format_version", "name", "lidar", "frame_rate_hz", "T_B_L", "T_B_C", "camera"});
  info.format_version = static_cast<int>(y.Integer(root, "format_version", "", 1, true, 1, 1));
  info.name = y.Text(root, "name", "", "");
  const YAML::Node lidar = y.Map(root, "lidar", "", true);
  y.CheckKeys(lidar, "lidar", {"model"});
  info.lidar_model = y.Text(lidar, "model", "lidar", "", true);
  info.frame_rate_hz = y.Number(root, "frame_rate_hz", "", 10, true, 0.1, 1000);
  info.T_B_L = RigidPose(y, y.Numbers(root, "T_B_L", "", 16, true), "T_B_L");
  if (root["T_B_C"]) info.T_B_C = RigidPose(y, y.Numbers(root, "T_B_C", "", 16, true), "T_B_C");
  if (const YAML::Node c = y.Map(root, "camera", "", false); c.IsMap()) info.camera = ReadCameraIntrinsics(y, c);
  return info;
}

Dataset Dataset::Open(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  if (!fs::is_directory(dir)) throw InputError(dir.string(), "", "", "dataset directory does not exist");
  const std::string yaml_path = (dir / "dataset.yaml").string();
  d.info_ = ReadDatasetInfo(LoadYamlFile(yaml_path), yaml_path);

  const std::string frames_path = (dir / "frames.csv").string();
  CsvReader csv(frames_path, {"frame", "t0", "t1", "lidar", "image"});
  std::map<long, std::string> seen;   // frame number → where it was first listed
  while (csv.Next()) {
    FrameRecord f;
    // Frame numbers name the output files (clouds/NNNNNN.pcd): one that does not fit an int, or
    // appears twice, would silently overwrite another frame's output.
    const long frame = csv.Integer("frame");
    if (frame < 0 || frame > kMaxFrameNumber)
      throw InputError(frames_path, csv.Where(), "frame", fmt::format("frame number {} is outside [0, {}]", frame, kMaxFrameNumber));
    if (const auto [it, fresh] = seen.emplace(frame, csv.Where()); !fresh)
      throw InputError(frames_path, csv.Where(), "frame", fmt::format("frame number {} appears twice (first at {})", frame, it->second));
    f.frame = static_cast<int>(frame);
    f.t0 = csv.Number("t0");
    f.t1 = csv.Number("t1");
    f.lidar = csv.Text("lidar");
    f.image = csv.Text("image");
    if (!(f.t1 > f.t0)) throw InputError(frames_path, csv.Where(), "t1", "frame end must be after its start t0");
    if (!d.frames_.empty() && f.t0 < d.frames_.back().t1 - kFrameTimeSlack_s)
      throw InputError(frames_path, csv.Where(), "t0", "frame starts before the previous frame ends (out of order)");
    if (f.lidar.empty()) throw InputError(frames_path, csv.Where(), "lidar", "empty path");
    d.frames_.push_back(f);
  }
  if (d.frames_.empty()) throw InputError(frames_path, "", "", "no frames");
  // Without poses.csv the run takes its ego-motion from the lidar odometry (SPEC §9).
  if (fs::exists(dir / "poses.csv")) d.poses_ = PoseStream(ReadPosesCsv((dir / "poses.csv").string()));
  if (fs::exists(dir / "imu.csv")) d.imu_ = ReadImuCsv((dir / "imu.csv").string());

  if (fs::exists(dir / "gt" / "ego.csv")) d.gt_ego_ = PoseStream(ReadPosesCsv((dir / "gt" / "ego.csv").string()));
  if (fs::exists(dir / "gt" / "objects.csv")) d.gt_objects_ = ReadObjectsCsv((dir / "gt" / "objects.csv").string());
  return d;
}

PointCloud Dataset::LoadCloud(size_t i) const {
  const FrameRecord& f = frames_.at(i);
  const std::string path = (dir_ / f.lidar).string();
  const std::string where = "frame " + std::to_string(f.frame);
  std::vector<PcdColumn> cols;
  try {
    cols = ReadPcd(path);
  } catch (const InputError& e) {
    throw InputError(path, where, e.field(), std::string(e.what()).substr(path.size() + 2));
  }
  const PcdColumn* x = FindColumn(cols, "x");
  const PcdColumn* yc = FindColumn(cols, "y");
  const PcdColumn* z = FindColumn(cols, "z");
  const PcdColumn* t = FindColumn(cols, "t");
  const PcdColumn* in = FindColumn(cols, "intensity");
  const PcdColumn* line = FindColumn(cols, "line");
  for (auto [c, name] : {std::pair{x, "x"}, {yc, "y"}, {z, "z"}, {t, "t"}})
    if (!c) throw InputError(path, where, name, "missing PCD field");
  const double span = f.t1 - f.t0;
  PointCloud cloud;
  const size_t n = x->values.size();
  cloud.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    const Vec3 p(x->values[k], yc->values[k], z->values[k]);
    if (!p.allFinite())
      throw InputError(path, fmt::format("{}, point {}", where, k), !std::isfinite(p.x()) ? "x" : !std::isfinite(p.y()) ? "y" : "z",
                       "non-finite coordinate");
    const double tk = t->values[k];
    if (!std::isfinite(tk) || tk < -kFrameTimeSlack_s || tk >= span + kFrameTimeSlack_s)
      throw InputError(path, fmt::format("{}, point {}", where, k), "t",
                       fmt::format("time {:.9f} s is outside the frame [0, {:.6f})", tk, span));
    if (k > 0 && tk < cloud.t.back() - kFrameTimeSlack_s)
      throw InputError(path, fmt::format("{}, point {}", where, k), "t",
                       fmt::format("time {:.9f} s is before the previous point's {:.9f} s (out of order)", tk, cloud.t.back()));
    cloud.push_back(p, in ? static_cast<float>(in->values[k]) : 0.0f, std::clamp(tk, 0.0, span),
                    line ? static_cast<uint8_t>(line->values[k]) : 0);
  }
  return cloud;
}

cv::Mat Dataset::LoadImage(size_t i) const {
  const FrameRecord& f = frames_.at(i);
  if (f.image.empty()) return {};
  return ReadImageFile((dir_ / f.image).string(), "frame " + std::to_string(f.frame), info_.camera ? &*info_.camera : nullptr);
}

cv::Mat ReadImageFile(const std::string& path, const std::string& where, const CameraIntrinsics* camera) {
  CheckRegularFile(path, where, "image");
  const auto size_error = [&](int w, int h) {
    return InputError(path, where, "image_size",
                      fmt::format("image is {}×{} pixels, the camera's calibration is {}×{}", w, h, camera->width, camera->height));
  };
  // A PNG's size is in its IHDR chunk (bytes 16–23, big-endian): checked before decoding, so a
  // header claiming 60000² pixels is refused instead of allocated.
  {
    std::ifstream in(path, std::ios::binary);
    unsigned char head[24] = {};
    in.read(reinterpret_cast<char*>(head), sizeof head);
    static constexpr unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (in.gcount() == sizeof head && std::equal(kPng, kPng + 8, head)) {
      auto be32 = [&](int at) {
        return (uint32_t{head[at]} << 24) | (uint32_t{head[at + 1]} << 16) | (uint32_t{head[at + 2]} << 8) | head[at + 3];
      };
      const uint32_t w = be32(16), h = be32(20);
      if (camera && (w != static_cast<uint32_t>(camera->width) || h != static_cast<uint32_t>(camera->height)))
        throw size_error(static_cast<int>(std::min<uint32_t>(w, INT32_MAX)), static_cast<int>(std::min<uint32_t>(h, INT32_MAX)));
      if (!camera && (w > 20000 || h > 20000)) throw InputError(path, where, "image_size", fmt::format("PNG header claims {}×{} pixels", w, h));
    }
  }
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw InputError(path, where, "image", std::string("not a readable image: ") + e.what());
  }
  if (img.empty()) throw InputError(path, where, "image", "not a readable image (corrupt?)");
  if (camera && (img.cols != camera->width || img.rows != camera->height)) throw size_error(img.cols, img.rows);
  return img;
}

std::vector<int32_t> Dataset::LoadLabels(size_t i) const {
  const FrameRecord& f = frames_.at(i);
  const fs::path path = dir_ / "gt" / "labels" / (FrameName(f.frame) + ".bin");
  if (!fs::exists(path)) return {};
  CheckRegularFile(path, "frame " + std::to_string(f.frame), "labels");
  std::ifstream in(path, std::ios::binary);
  std::vector<int32_t> labels(fs::file_size(path) / sizeof(int32_t));
  in.read(reinterpret_cast<char*>(labels.data()), static_cast<std::streamsize>(labels.size() * sizeof(int32_t)));
  return labels;
}

DatasetWriter::DatasetWriter(const fs::path& dir, bool overwrite) : staged_(dir, overwrite, "dataset") {
  fs::create_directories(staged_.staging() / "lidar");
}

void DatasetWriter::WriteInfo(const DatasetInfo& info) {
  std::string s = "format_version: 1\n";
  if (!info.name.empty()) s += "name: " + info.name + "\n";
  s += "lidar: {model: " + info.lidar_model + "}\n";
  s += fmt::format("frame_rate_hz: {}\n", info.frame_rate_hz);
  s += "T_B_L: " + MatrixLine(info.T_B_L) + "\n";
  s += "T_B_C: " + MatrixLine(info.T_B_C) + "\n";
  if (info.camera) {
    const auto& K = *info.camera;
    s += fmt::format("camera: {{width: {}, height: {}, fx: {}, fy: {}, cx: {}, cy: {}}}\n", K.width, K.height, K.fx,
                     K.fy, K.cx, K.cy);
  }
  WriteTextAtomic(staged_.staging() / "dataset.yaml", s);
}

void DatasetWriter::WriteFrame(int frame, double t0, double t1, const PointCloud& c, const std::vector<int32_t>* labels,
                               const cv::Mat* image) {
  FrameRecord rec{frame, t0, t1, "lidar/" + FrameName(frame) + ".pcd", ""};
  std::vector<PcdColumn> cols = PointColumns(c);
  PcdColumn line{"line", PcdType::kUint8, std::vector<double>(c.line.begin(), c.line.end())};
  cols.push_back(std::move(line));
  WritePcd((staged_.staging() / rec.lidar).string(), cols);
  if (image && !image->empty()) {
    fs::create_directories(staged_.staging() / "camera");
    rec.image = "camera/" + FrameName(frame) + ".png";
    const fs::path p = staged_.staging() / rec.image;
    if (!cv::imwrite(p.string(), *image, {cv::IMWRITE_PNG_COMPRESSION, 1}))
      throw InputError(p.string(), "frame " + std::to_string(frame), "image", "PNG write failed");
  }
  if (labels) {
    fs::create_directories(staged_.staging() / "gt" / "labels");
    std::ofstream out(staged_.staging() / "gt" / "labels" / (FrameName(frame) + ".bin"), std::ios::binary);
    out.write(reinterpret_cast<const char*>(labels->data()), static_cast<std::streamsize>(labels->size() * sizeof(int32_t)));
  }
  frames_.push_back(rec);
}

void DatasetWriter::WritePoses(const std::vector<StampedPose>& poses) {
  WriteTextAtomic(staged_.staging() / "poses.csv", PosesCsv(poses));
}

void DatasetWriter::WriteImu(const std::vector<odometry::ImuSample>& imu) {
  WriteTextAtomic(staged_.staging() / "imu.csv", ImuCsv(imu));
}

void DatasetWriter::WriteGroundTruth(const std::vector<StampedPose>& ego, const std::vector<ObjectState>& objects) {
  fs::create_directories(staged_.staging() / "gt");
  WriteTextAtomic(staged_.staging() / "gt" / "ego.csv", PosesCsv(ego));
  std::string s = "t,id,class,x,y,z,yaw,l,w,h,vx,vy,vz,yaw_rate\n";
  for (const ObjectState& o : objects) {
    const Vec3& p = o.box.bottom_center;
    s += fmt::format("{:.6f},{},{},{:.6f},{:.6f},{:.6f},{:.9f},{:.4f},{:.4f},{:.4f},{:.6f},{:.6f},{:.6f},{:.9f}\n", o.t, o.id,
                     o.cls, p.x(), p.y(), p.z(), o.box.yaw, o.box.l, o.box.w, o.box.h, o.velocity.x(), o.velocity.y(),
                     o.velocity.z(), o.yaw_rate);
  }
  WriteTextAtomic(staged_.staging() / "gt" / "objects.csv", s);
}

void DatasetWriter::Commit() {
  std::string s = "frame,t0,t1,lidar,image\n";
  for (const FrameRecord& f : frames_) s += fmt::format("{},{:.9f},{:.9f},{},{}\n", f.frame, f.t0, f.t1, f.lidar, f.image);
  WriteTextAtomic(staged_.staging() / "frames.csv", s);
  staged_.Commit();
}

}  // namespace lidvel::io
