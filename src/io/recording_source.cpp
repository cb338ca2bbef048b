// Any Recording (io/recording.hpp) — ROS 1 bags, a ROS 2 recording — as the frame stream `run`
// reads (io/frame_source.hpp, SPEC §9), and `lidvel info`: topic choice, the lidar index by header
// stamp, poses, extrinsics from /tf_static, camera info, images matched to frames, the IMU. The
// messages are decoded by io/ros_messages.cpp in the recording's wire format.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <functional>
#include <map>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <type_traits>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "io/files.hpp"
#include "io/frame_source.hpp"
#include "io/recording.hpp"
#include "io/ros_messages.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

// genmsg's MD5 of livox_ros_driver{,2}/CustomMsg (src/io/livox_msg/CustomMsg.msg); the tests
// recompute it from the .msg text with genmsg. ROS 2 recordings carry no MD5.
constexpr char kLivoxMd5[] = "e4d6829bdfe657cb6c21a746c86b21a6";
const std::set<std::string> kLivoxTypes = {"livox_ros_driver/CustomMsg", "livox_ros_driver2/CustomMsg"};
const std::string kPointCloud2 = "sensor_msgs/PointCloud2";
const std::string kImage = "sensor_msgs/Image";
const std::string kCompressedImage = "sensor_msgs/CompressedImage";
const std::string kCameraInfo = "sensor_msgs/CameraInfo";
const std::string kOdometry = "nav_msgs/Odometry";
const std::string kPoseStamped = "geometry_msgs/PoseStamped";
const std::string kImu = "sensor_msgs/Imu";
const std::string kTf = "tf2_msgs/TFMessage";
constexpr int64_t kNsPerS = 1000000000;
// Without two lidar frames to measure the period, the Livox default of 10 Hz.
constexpr int64_t kDefaultPeriod_ns = 100000000;

// One lidar message decoded: its start (ns since the epoch) and points with times since it.
struct LidarScan {
  MsgHeader header;
  int64_t t0_ns = 0;
  int64_t last_point_ns = 0;   // the latest point's time since t0
  PointCloud cloud;
  std::vector<uint32_t> index;   // filled only when points were dropped (tag filter)
  size_t dropped = 0;
};

// livox_ros_driver/CustomMsg: Header header, uint64 timebase (ns), uint32 point_num, uint8
// lidar_id, uint8[3] rsvd, CustomPoint[] points {uint32 offset_time (ns since timebase), float32
// x y z, uint8 reflectivity, tag, line}: 19 packed bytes a point.
LidarScan DecodeLivox(const LivoxMsg& m, bool with_points, unsigned tag_mask) {
  LidarScan s;
  s.header = m.header;
  const size_t n = m.points.size();
  // Drivers set timebase to the first point's time; a zero timebase (some replays) falls back to the stamp.
  if (m.timebase > (uint64_t{1} << 62)) throw MessageError{"timebase", fmt::format("{} ns is no time (after the year 2116)", m.timebase)};
  s.t0_ns = m.timebase != 0 ? static_cast<int64_t>(m.timebase) : s.header.stamp_ns;
  if (with_points) s.cloud.reserve(n);
  uint32_t prev = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const LivoxPointMsg& p = m.points[i];
    if (p.offset_time < prev)
      throw MessageError{fmt::format("points[{}].offset_time", i),
                         fmt::format("{} ns is before the previous point's {} ns (out of order)", p.offset_time, prev)};
    prev = p.offset_time;
    s.last_point_ns = std::max<int64_t>(s.last_point_ns, p.offset_time);
    if (!with_points) continue;
    if ((p.tag & tag_mask) != 0) {
      ++s.dropped;
      continue;
    }
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw MessageError{fmt::format("points[{}].x", i), "non-finite coordinate"};
    KeepPoint(s.cloud, s.index, i, Vec3(p.x, p.y, p.z), static_cast<float>(p.reflectivity), static_cast<double>(p.offset_time) / 1e9, p.line);
  }
  return s;
}

// sensor_msgs/PointCloud2 with a per-point time, in the layouts of common drivers, told apart by
// the time field's name, type and value range (docs/bags.md):
//   timestamp float64 > 1e15      absolute ns   (livox_ros_driver2)
//   timestamp float64 in 1e8..1e11 absolute s   (Hesai)
//   offset_time uint32            ns since the header stamp (Livox-style)
//   t uint32                      ns since the header stamp (Ouster)
//   time float32                  s since the header stamp, may be negative (Velodyne)
enum class TimeKind { kAbsNs, kAbsS, kRelNs, kRelS };
// sensor_msgs/PointField datatypes.
enum : uint8_t { kInt8 = 1, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

double FieldValue(const uint8_t* p, uint8_t datatype) {
  switch (datatype) {
    case kInt8: return static_cast<double>(*reinterpret_cast<const int8_t*>(p));
    case kUint8: return static_cast<double>(*p);
    case kInt16: { int16_t v; std::memcpy(&v, p, 2); return v; }
    case kUint16: { uint16_t v; std::memcpy(&v, p, 2); return v; }
    case kInt32: { int32_t v; std::memcpy(&v, p, 4); return v; }
    case kUint32: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case kFloat32: { float v; std::memcpy(&v, p, 4); return v; }
    default: { double v; std::memcpy(&v, p, 8); return v; }
  }
}
size_t FieldSize(uint8_t datatype) {
  switch (datatype) {
    case kInt8: case kUint8: return 1;
    case kInt16: case kUint16: return 2;
    case kFloat64: return 8;
    default: return 4;
  }
}
const char* FieldTypeName(uint8_t datatype) {
  static const char* names[] = {"?", "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return datatype <= 8 ? names[datatype] : "?";
}

LidarScan DecodePointCloud2(const PointCloud2Msg& m, bool with_points) {
  LidarScan s;
  s.header = m.header;
  if (m.is_bigendian) throw MessageError{"is_bigendian", "big-endian point clouds are not supported"};
  const PointFieldMsg* f_xyz[3] = {nullptr, nullptr, nullptr};
  const PointFieldMsg *f_int = nullptr, *f_time = nullptr, *f_line = nullptr;
  std::string found;
  for (const auto& f : m.fields) {
    found += fmt::format("{}{}:{}", found.empty() ? "" : " ", f.name, FieldTypeName(f.datatype));
    if (f.name == "x") f_xyz[0] = &f;
    if (f.name == "y") f_xyz[1] = &f;
    if (f.name == "z") f_xyz[2] = &f;
    if (f.name == "intensity" || (f.name == "reflectivity" && !f_int)) f_int = &f;
    if (f.name == "ring" || f.name == "line") f_line = &f;
    if (f.name == "timestamp" || f.name == "offset_time" || f.name == "t" || f.name == "time") f_time = &f;
  }
  for (int a = 0; a < 3; ++a)
    if (!f_xyz[a] || (f_xyz[a]->datatype != kFloat32 && f_xyz[a]->datatype != kFloat64))
      throw MessageError{"fields", fmt::format("no float x, y and z fields (found: {})", found)};
  TimeKind kind;
  if (!f_time) {
    throw MessageError{"fields", fmt::format("no per-point time field (found: {}); known: timestamp float64 (absolute ns or s), "
                                             "offset_time uint32 ns, t uint32 ns, time float32 s", found)};
  } else if (f_time->name == "timestamp" && f_time->datatype == kFloat64) {
    kind = TimeKind::kAbsNs;   // refined below from the value range
  } else if ((f_time->name == "offset_time" || f_time->name == "t") && f_time->datatype == kUint32) {
    kind = TimeKind::kRelNs;
  } else if (f_time->name == "time" && f_time->datatype == kFloat32) {
    kind = TimeKind::kRelS;
  } else {
    throw MessageError{f_time->name, fmt::format("time field '{}' of type {} is not a known layout (found: {})", f_time->name,
                                                 FieldTypeName(f_time->datatype), found)};
  }
  const size_t n = static_cast<size_t>(m.width) * m.height;
  for (const auto* f : {f_xyz[0], f_xyz[1], f_xyz[2], f_int, f_time, f_line})
    if (f && f->offset + FieldSize(f->datatype) > m.point_step)
      throw MessageError{f->name, fmt::format("field at offset {} overruns point_step {}", f->offset, m.point_step)};
  if (m.point_step == 0 && n > 0) throw MessageError{"point_step", "0 bytes per point"};
  if (n > 0 && n > m.data.size() / m.point_step)   // by division: width · height · point_step can overflow
    throw MessageError{"data", fmt::format("{} × {} points of {} bytes do not fit in {} bytes of data (truncated)", m.width, m.height,
                                           m.point_step, m.data.size())};
  // Each point's time in ns since the stamp (relative layouts) or since the epoch (absolute).
  std::vector<int64_t> t_ns(n);
  for (size_t i = 0; i < n; ++i) {
    const double v = FieldValue(m.data.data() + i * m.point_step + f_time->offset, f_time->datatype);
    if (!std::isfinite(v)) throw MessageError{fmt::format("{}[{}]", f_time->name, i), "non-finite time"};
    // A point more than a minute from its message's stamp is no point of this scan.
    constexpr double kMaxOffset_s = 60;
    const double stamp_s = static_cast<double>(s.header.stamp_ns) * 1e-9;
    const double off_s = kind == TimeKind::kRelNs ? v * 1e-9 : kind == TimeKind::kRelS ? v : v > 1e15 ? v * 1e-9 - stamp_s : v - stamp_s;
    if (!(std::abs(off_s) <= kMaxOffset_s))
      throw MessageError{fmt::format("{}[{}]", f_time->name, i), fmt::format("time {} is more than {} s from the message's stamp", v, kMaxOffset_s)};
    if (kind == TimeKind::kAbsNs || kind == TimeKind::kAbsS) {
      if (i == 0) {
        if (v > 1e15) kind = TimeKind::kAbsNs;
        else if (v > 1e8 && v < 1e11) kind = TimeKind::kAbsS;
        else
          throw MessageError{"timestamp", fmt::format("float64 timestamp {} is neither absolute ns (> 1e15) nor absolute s "
                                                      "(1e8 … 1e11)", v)};
      }
      t_ns[i] = kind == TimeKind::kAbsNs ? std::llround(v) : std::llround(v * 1e9);
    } else {
      t_ns[i] = kind == TimeKind::kRelNs ? static_cast<int64_t>(v) : std::llround(v * 1e9);
    }
  }
  const bool absolute = kind == TimeKind::kAbsNs || kind == TimeKind::kAbsS;
  const int64_t t_min = n ? *std::min_element(t_ns.begin(), t_ns.end()) : 0;
  // The frame starts at the header stamp unless points precede it (Velodyne stamps the last packet).
  s.t0_ns = absolute ? std::min(s.header.stamp_ns, n ? t_min : s.header.stamp_ns) : s.header.stamp_ns + std::min<int64_t>(0, t_min);
  const int64_t shift = absolute ? -s.t0_ns : s.header.stamp_ns - s.t0_ns;
  if (with_points) s.cloud.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = m.data.data() + i * m.point_step;
    const int64_t dt = t_ns[i] + shift;
    if (i > 0 && t_ns[i] < t_ns[i - 1])
      throw MessageError{fmt::format("{}[{}]", f_time->name, i), "time before the previous point's (out of order)"};
    s.last_point_ns = std::max(s.last_point_ns, dt);
    if (!with_points) continue;
    const Vec3 xyz(FieldValue(p + f_xyz[0]->offset, f_xyz[0]->datatype), FieldValue(p + f_xyz[1]->offset, f_xyz[1]->datatype),
                   FieldValue(p + f_xyz[2]->offset, f_xyz[2]->datatype));
    if (!xyz.allFinite()) throw MessageError{fmt::format("x[{}]", i), "non-finite coordinate"};
    s.cloud.push_back(xyz.cast<float>().cast<double>(), f_int ? static_cast<float>(FieldValue(p + f_int->offset, f_int->datatype)) : 0.0f,
                      static_cast<double>(dt) / 1e9,
                      f_line ? static_cast<uint8_t>(FieldValue(p + f_line->offset, f_line->datatype)) : 0);
  }
  return s;
}

// Topic choice for one role: by type when unambiguous, else the named topic. `notes` says why
// every other topic was not taken (for `info`).
struct Choice {
  std::string topic;   // empty: none
  std::string error;   // non-empty: run cannot proceed for this role
  std::vector<std::string> notes;
};

bool LidarType(const TopicStat& s) { return kLivoxTypes.count(s.type) || s.type == kPointCloud2; }

Choice Choose(const Recording& bags, const std::string& role, const std::string& option, const std::string& named,
              const std::function<bool(const std::string&, const TopicStat&)>& fits, const std::string& wanted) {
  Choice c;
  std::vector<std::string> candidates;
  for (const auto& [topic, s] : bags.stats()) {
    if (!fits(topic, s)) continue;
    if (kLivoxTypes.count(s.type) && !s.md5.empty() && s.md5 != kLivoxMd5) {
      c.notes.push_back(fmt::format("{}: {} with MD5 {} (expected {}): a different definition, not read", topic, s.type, s.md5, kLivoxMd5));
      continue;
    }
    candidates.push_back(topic);
  }
  if (!named.empty()) {
    const auto it = bags.stats().find(named);
    if (it == bags.stats().end()) {
      c.error = fmt::format("{} topic {} (given by {}) is not in the bags", role, named, option);
    } else if (std::find(candidates.begin(), candidates.end(), named) == candidates.end()) {
      c.error = fmt::format("{} topic {} has type {}; expected {}", role, named, it->second.type, wanted);
    } else {
      c.topic = named;
    }
    for (const auto& t : candidates)
      if (t != named) c.notes.push_back(fmt::format("{}: not taken, {} names {}", t, option, named));
    return c;
  }
  if (candidates.size() == 1) {
    c.topic = candidates.front();
  } else if (candidates.size() > 1) {
    std::string list;
    for (const auto& t : candidates) list += (list.empty() ? "" : ", ") + t;
    c.error = fmt::format("several {} topics ({}): choose one with {}", role, list, option);
    for (const auto& t : candidates) c.notes.push_back(fmt::format("{}: ambiguous, name it with {}", t, option));
  }
  return c;
}

struct Choices {
  Choice lidar, image, camera_info, poses, imu;
};

Choices ChooseTopics(const Recording& bags, const BagOptions& o) {
  Choices c;
  c.lidar = Choose(bags, "lidar", "--lidar-topic", o.lidar_topic, [](const std::string&, const TopicStat& s) { return LidarType(s); },
                   "livox_ros_driver/CustomMsg, livox_ros_driver2/CustomMsg or sensor_msgs/PointCloud2");
  if (c.lidar.topic.empty() && c.lidar.error.empty()) c.lidar.error = "no lidar topic (livox_ros_driver/CustomMsg, livox_ros_driver2/CustomMsg or sensor_msgs/PointCloud2) in the bags";
  c.image = Choose(bags, "image", "--image-topic", o.image_topic,
                   [](const std::string&, const TopicStat& s) { return s.type == kImage || s.type == kCompressedImage; },
                   "sensor_msgs/Image or sensor_msgs/CompressedImage");
  // The camera info beside the image: same namespace (…/image_raw → …/camera_info) when several.
  std::string ns;
  if (!c.image.topic.empty()) {
    ns = c.image.topic.substr(0, c.image.topic.rfind('/'));
    if (c.image.topic.size() > 11 && c.image.topic.compare(c.image.topic.size() - 11, 11, "/compressed") == 0) ns = ns.substr(0, ns.rfind('/'));
  }
  std::string info_named = o.camera_info_topic;
  if (info_named.empty() && !ns.empty() && bags.stats().count(ns + "/camera_info")) info_named = ns + "/camera_info";
  c.camera_info = Choose(bags, "camera info", "--camera-info-topic", info_named,
                         [](const std::string&, const TopicStat& s) { return s.type == kCameraInfo; }, "sensor_msgs/CameraInfo");
  c.poses = Choose(bags, "pose", "--pose-topic", o.pose_topic,
                   [](const std::string&, const TopicStat& s) { return s.type == kOdometry || s.type == kPoseStamped; },
                   "nav_msgs/Odometry or geometry_msgs/PoseStamped (or tf2_msgs/TFMessage on /tf)");
  if (c.poses.topic.empty() && c.poses.error.empty()) {
    if (bags.stats().count("/tf") && bags.stats().at("/tf").type == kTf) {
      c.poses.topic = "/tf";
      c.poses.notes.push_back(fmt::format("/tf: no Odometry or PoseStamped topic, so {} → {} from /tf", o.world_frame, o.base_frame));
    } else {
      // Without poses the run uses the lidar odometry (SPEC §9).
      c.poses.notes.push_back("no pose topic (nav_msgs/Odometry, geometry_msgs/PoseStamped, or /tf with map → base_link): run uses the lidar odometry");
    }
  }
  if (!o.pose_topic.empty() && o.pose_topic == "/tf" && bags.stats().count("/tf")) {
    c.poses.topic = "/tf";
    c.poses.error.clear();
  }
  c.imu = Choose(bags, "imu", "--imu-topic", o.imu_topic, [](const std::string&, const TopicStat& s) { return s.type == kImu; },
                 "sensor_msgs/Imu");
  return c;
}

// The transform tree of /tf_static (and /tf, first sample of each edge): child → (parent, T_parent_child).
class TfTree {
 public:
  void Add(const PoseMsg& t) {
    std::string child = Strip(t.child_frame_id), parent = Strip(t.header.frame_id);
    if (edges_.count(child)) return;
    const auto& r = t.orientation;
    const Eigen::Quaterniond q(r[0], r[1], r[2], r[3]);
    edges_[child] = {parent, MakePose(Vec3(t.position[0], t.position[1], t.position[2]), q.normalized().toRotationMatrix())};
  }
  // T_a_b, when a and b are in one tree.
  std::optional<Iso3> Lookup(const std::string& a, const std::string& b) const {
    const auto [root_a, T_ra] = ToRoot(Strip(a));
    const auto [root_b, T_rb] = ToRoot(Strip(b));
    if (root_a != root_b) return std::nullopt;
    return T_ra.inverse() * T_rb;
  }
  static std::string Strip(const std::string& f) { return !f.empty() && f[0] == '/' ? f.substr(1) : f; }

 private:
  std::pair<std::string, Iso3> ToRoot(std::string f) const {
    Iso3 T = Iso3::Identity();
    for (int depth = 0; depth < 64; ++depth) {
      const auto it = edges_.find(f);
      if (it == edges_.end()) break;
      T = it->second.second * T;
      f = it->second.first;
    }
    return {f, T};
  }
  std::map<std::string, std::pair<std::string, Iso3>> edges_;
};

// --calib: what the bag lacks or gets wrong, in dataset.yaml's terms.
struct Calib {
  std::optional<Iso3> T_B_L, T_B_C;
  std::optional<CameraIntrinsics> camera;
  std::optional<std::vector<double>> D;
};
Calib LoadCalib(const std::string& path) {
  Calib c;
  if (path.empty()) return c;
  const YAML::Node root = LoadYamlFile(path);
  const YamlContext y(path);
  y.CheckKeys(root, "", {"T_B_L", "T_B_C", "camera", "D"});
  if (root["T_B_L"]) c.T_B_L = RigidPose(y, y.Numbers(root, "T_B_L", "", 16, true), "T_B_L");
  if (root["T_B_C"]) c.T_B_C = RigidPose(y, y.Numbers(root, "T_B_C", "", 16, true), "T_B_C");
  if (const YAML::Node k = y.Map(root, "camera", "", false); k.IsMap()) c.camera = ReadCameraIntrinsics(y, k);
  if (root["D"]) {
    if (!root["D"].IsSequence()) y.Fail("D", "expected a list of distortion coefficients (plumb-bob k1 k2 p1 p2 k3)");
    std::vector<double> d;
    for (const auto& v : root["D"]) d.push_back(v.as<double>());
    c.D = d;
  }
  return c;
}

class RecordingSource : public FrameSource {
 public:
  RecordingSource(std::unique_ptr<Recording> recording, const BagOptions& o) : owned_(std::move(recording)), bags_(*owned_), o_(o) {
    const Choices c = ChooseTopics(bags_, o_);
    // Without a pose topic the run uses the lidar odometry (SPEC §9); an ambiguous one is an error.
    const bool no_poses = c.poses.topic.empty();
    for (const Choice* ch : {&c.lidar, &c.poses, &c.imu})
      if (!ch->error.empty()) throw InputError(bags_.paths().front(), "", "", ch->error + " (see `lidvel info`)");
    if (!c.image.error.empty()) throw InputError(bags_.paths().front(), "", "", c.image.error + " (see `lidvel info`)");
    lidar_topic_ = c.lidar.topic;
    image_topic_ = c.image.topic;
    lidar_type_ = bags_.stats().at(lidar_topic_).type;
    const Calib calib = LoadCalib(o_.calib);
    IndexLidar();
    if (!no_poses) ReadPoses(c.poses.topic);
    ReadExtrinsics(calib, c);
    if (!c.imu.topic.empty()) ReadImu(c.imu.topic);
    if (!image_topic_.empty()) IndexImages();
  }
  const std::vector<odometry::ImuSample>* imu() const override { return imu_.empty() ? nullptr : &imu_; }

  size_t size() const override { return frames_.size(); }
  const pipeline::SensorRig& rig() const override { return rig_; }
  const PoseStream& poses() const override { return poses_; }
  double frame_rate_hz() const override { return 1e9 / static_cast<double>(period_ns_); }
  int64_t time_origin_ns() const override { return origin_ns_; }
  std::pair<double, double> Span(size_t k) const override { return {Rel(frames_[k].t0_ns), Rel(frames_[k].t1_ns)}; }

  SourceFrame Load(size_t k, bool with_image) override {
    const Frame& fr = frames_[k];
    const MessageRef& ref = lidar_[fr.lidar];
    SourceFrame s;
    s.frame = static_cast<int>(k);
    s.where = fmt::format("{}: {} (frame {})", bags_.path(ref), bags_.Where(ref, lidar_topic_), k);
    LidarScan scan = Decode(ref, true);
    if (scan.cloud.empty()) throw InputError(bags_.path(ref), bags_.Where(ref, lidar_topic_), "points", fmt::format("empty frame {}", k));
    s.cloud = std::move(scan.cloud);
    s.index = std::move(scan.index);
    points_dropped_ += scan.dropped;
    s.t0 = Rel(fr.t0_ns);
    s.t1 = Rel(fr.t1_ns);
    if (with_image && fr.image >= 0) {
      s.image = LoadImage(images_[static_cast<size_t>(fr.image)]);
      s.image_t = Rel(images_[static_cast<size_t>(fr.image)].stamp_ns);
    }
    return s;
  }

  nlohmann::ordered_json Describe() const override {
    nlohmann::ordered_json j;
    j["kind"] = bags_.kind();
    j["time_origin_ns"] = origin_ns_;
    j["time_origin"] = AbsoluteTimeText(origin_ns_, 0);
    j["lidar_topic"] = lidar_topic_;
    j["lidar_type"] = lidar_type_;
    j["image_topic"] = image_topic_;
    j["pose_topic"] = pose_topic_;
    if (!imu_topic_.empty())
      j["imu"] = {{"topic", imu_topic_}, {"frame", imu_frame_}, {"samples", imu_.size()}, {"accel_units", imu_units_}};
    j["frame_period_s"] = static_cast<double>(period_ns_) * 1e-9;
    j["lidar_frame"] = lidar_frame_;
    j["camera_frame"] = camera_frame_;
    j["frames_with_image"] = frames_with_image_;
    j["images_without_frame"] = images_without_frame_;
    j["image_distortion"] = undistort_ ? "undistorted (plumb_bob)" : "none";
    j["livox_tag_mask"] = o_.livox_tag_mask;
    j["points_dropped_by_tag"] = points_dropped_;
    return j;
  }

 private:
  struct Frame {
    int64_t t0_ns = 0, t1_ns = 0;
    size_t lidar = 0;   // into lidar_
    int image = -1;     // into images_
  };

  // Division, not a multiplication by 1e-9: ns / 1e9 is the double nearest the decimal seconds, the
  // same value a dataset's "0.195000000" parses to, so both inputs give the pipeline equal times.
  double Rel(int64_t t_ns) const { return static_cast<double>(t_ns - origin_ns_) / 1e9; }

  LidarScan Decode(const MessageRef& ref, bool with_points) const {
    try {
      if (lidar_type_ == kPointCloud2) return DecodePointCloud2(Read(ref, lidar_topic_, ReadPointCloud2), with_points);
      return DecodeLivox(Read(ref, lidar_topic_, ReadLivox), with_points, o_.livox_tag_mask);
    } catch (const MessageError& e) {
      throw InputError(bags_.path(ref), bags_.Where(ref, lidar_topic_), e.field, e.what);
    }
  }

  // Frame k is the k-th lidar message by its start stamp (Livox: timebase), never by bag position.
  void IndexLidar() {
    std::vector<int64_t> last_point;
    lidar_ = bags_.Index(lidar_topic_);
    for (MessageRef& ref : lidar_) {
      const LidarScan s = Decode(ref, false);
      ref.stamp_ns = s.t0_ns;
      last_point.push_back(s.last_point_ns);
      if (lidar_frame_.empty()) lidar_frame_ = TfTree::Strip(s.header.frame_id);
    }
    std::vector<size_t> order(lidar_.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return lidar_[a].stamp_ns < lidar_[b].stamp_ns; });
    for (size_t i = 1; i < order.size(); ++i) {
      const MessageRef &a = lidar_[order[i - 1]], &b = lidar_[order[i]];
      if (a.stamp_ns == b.stamp_ns)
        throw InputError(bags_.path(b), bags_.Where(b, lidar_topic_), "header.stamp",
                         fmt::format("same start {} as {} in {} (a recording given twice?)", AbsoluteTimeText(a.stamp_ns, 0),
                                     bags_.Where(a, lidar_topic_), bags_.path(a)));
    }
    // The period: the median spacing of the frame starts.
    std::vector<int64_t> gaps;
    for (size_t i = 1; i < order.size(); ++i) gaps.push_back(lidar_[order[i]].stamp_ns - lidar_[order[i - 1]].stamp_ns);
    period_ns_ = kDefaultPeriod_ns;
    if (!gaps.empty()) {
      std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
      period_ns_ = gaps[gaps.size() / 2];
    }
    for (size_t i : order) {
      Frame f;
      f.t0_ns = lidar_[i].stamp_ns;
      // A frame spans one period, or more when its last point is later (a driver's longer scan).
      f.t1_ns = f.t0_ns + std::max(period_ns_, last_point[i] + 1);
      f.lidar = i;
      frames_.push_back(f);
    }
    if (frames_.empty()) throw InputError(bags_.paths().front(), "topic " + lidar_topic_, "", "no lidar messages");
    origin_ns_ = frames_.front().t0_ns;
  }

  void ReadPoses(const std::string& topic) {
    pose_topic_ = topic;
    const std::string type = bags_.stats().at(topic).type;
    std::vector<std::pair<int64_t, Iso3>> samples;
    auto add = [&](const MessageRef& ref, const PoseMsg& p) {
      const Eigen::Quaterniond q(p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3]);
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw InputError(bags_.path(ref), bags_.Where(ref, topic), "pose.orientation", fmt::format("quaternion norm {:.6f} is not 1", q.norm()));
      const Vec3 x(p.position[0], p.position[1], p.position[2]);
      if (!x.allFinite()) throw InputError(bags_.path(ref), bags_.Where(ref, topic), "pose.position", "non-finite position");
      samples.emplace_back(p.header.stamp_ns, MakePose(x, q.normalized().toRotationMatrix()));
    };
    const std::vector<MessageRef> refs = bags_.Index(topic);
    for (const MessageRef& ref : refs) {
      if (type == kOdometry) {
        add(ref, Read(ref, topic, ReadOdometry));
      } else if (type == kPoseStamped) {
        add(ref, Read(ref, topic, ReadPoseStamped));
      } else {
        for (const PoseMsg& t : Read(ref, topic, ReadTfMessage))
          if (TfTree::Strip(t.header.frame_id) == o_.world_frame && TfTree::Strip(t.child_frame_id) == o_.base_frame) add(ref, t);
      }
    }
    if (samples.empty())
      throw InputError(bags_.paths().front(), "topic " + topic, "",
                       type == kTf ? fmt::format("no {} → {} transforms (frame names: --world-frame, --base-frame)", o_.world_frame, o_.base_frame)
                                   : "no pose messages");
    // Order by stamp (arrival order may differ); a sample repeated across split files counts once.
    std::stable_sort(samples.begin(), samples.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<StampedPose> poses;
    int64_t last = 0;
    for (const auto& [t, T] : samples) {
      if (!poses.empty() && t == last) continue;
      poses.push_back({Rel(t), T});
      last = t;
    }
    poses_ = PoseStream(std::move(poses));
  }

  // sensor_msgs/Imu into the body frame: rotated by the IMU frame's mount (from /tf, or the
  // lidar's when it shares the lidar's frame id — Livox's built-in IMU). Livox reports the
  // acceleration in g, other drivers in m/s²: the median magnitude (≈ 1 or ≈ 9.8, gravity
  // dominating) decides, and run.json says which was found.
  void ReadImu(const std::string& topic) {
    imu_topic_ = topic;
    std::vector<std::pair<int64_t, odometry::ImuSample>> raw;
    std::optional<Mat3> R_B_I;
    for (const MessageRef& ref : bags_.Index(topic)) {
      const auto m = Read(ref, topic, io::ReadImu);
      if (!R_B_I) {
        imu_frame_ = TfTree::Strip(m.header.frame_id);
        if (imu_frame_ == lidar_frame_) R_B_I = rig_.T_B_L.linear();
        else if (const auto T = tf_.Lookup(o_.base_frame, imu_frame_)) R_B_I = T->linear();
        else
          throw InputError(bags_.path(ref), bags_.Where(ref, topic), "header.frame_id",
                           fmt::format("no transform {} → {} for the IMU in /tf_static or /tf", o_.base_frame, imu_frame_));
      }
      odometry::ImuSample sm;
      sm.gyro = *R_B_I * Vec3(m.angular_velocity[0], m.angular_velocity[1], m.angular_velocity[2]);
      sm.accel = *R_B_I * Vec3(m.linear_acceleration[0], m.linear_acceleration[1], m.linear_acceleration[2]);
      if (!sm.gyro.allFinite() || !sm.accel.allFinite())
        throw InputError(bags_.path(ref), bags_.Where(ref, topic), "angular_velocity", "non-finite value");
      raw.emplace_back(m.header.stamp_ns, sm);
    }
    std::stable_sort(raw.begin(), raw.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<double> mag;
    for (const auto& [t, sm] : raw) mag.push_back(sm.accel.norm());
    double scale = 1.0;
    imu_units_ = "m/s²";
    if (!mag.empty()) {
      std::nth_element(mag.begin(), mag.begin() + static_cast<long>(mag.size() / 2), mag.end());
      const double med = mag[mag.size() / 2];
      if (med > 0.5 && med < 2.0) scale = 9.80665, imu_units_ = "g (converted to m/s²)";
      else if (!(med > 5 && med < 20)) imu_units_ = fmt::format("m/s² (assumed: median |a| {:.3g} is neither ≈ 1 g nor ≈ 9.8 m/s²)", med);
    }
    int64_t last = INT64_MIN;
    for (auto& [t, sm] : raw) {
      if (t == last) continue;   // a sample repeated across split files counts once
      sm.t = Rel(t);
      sm.accel *= scale;
      imu_.push_back(sm);
      last = t;
    }
  }

  void ReadExtrinsics(const Calib& calib, const Choices& c) {
    TfTree& tree = tf_;
    for (const char* topic : {"/tf_static", "/tf"}) {
      const auto it = bags_.stats().find(topic);
      if (it == bags_.stats().end() || it->second.type != kTf) continue;
      if (std::string(topic) == "/tf" && calib.T_B_L && (image_topic_.empty() || calib.T_B_C)) continue;
      // /tf can be long (100 Hz and more): its first seconds carry every edge a static rig has.
      for (const MessageRef& ref : bags_.Index(topic)) {
        const auto m = Read(ref, topic, ReadTfMessage);
        for (const PoseMsg& t : m)
          if (!(TfTree::Strip(t.header.frame_id) == o_.world_frame && TfTree::Strip(t.child_frame_id) == o_.base_frame)) tree.Add(t);
      }
    }
    auto missing = [&](const std::string& what, const std::string& frame, const std::string& key) {
      return InputError(bags_.paths().front(), "", key,
                        fmt::format("no transform {} → {} ({}) in /tf_static or /tf: supply {} in a --calib FILE.yaml "
                                    "(16 numbers, row-major 4×4, as in dataset.yaml), or set --base-frame",
                                    o_.base_frame, frame.empty() ? "?" : frame, what, key));
    };
    if (calib.T_B_L) rig_.T_B_L = *calib.T_B_L;
    else if (const auto T = tree.Lookup(o_.base_frame, lidar_frame_)) rig_.T_B_L = *T;
    else throw missing("the lidar's header frame_id", lidar_frame_, "T_B_L");
    if (image_topic_.empty()) return;
    // The camera: frame id, intrinsics and distortion from its first image and camera info.
    const std::vector<MessageRef> first = bags_.Index(image_topic_);
    if (!first.empty()) {
      camera_frame_ = TfTree::Strip(Read(first.front(), image_topic_, [](WireReader& r) { return r.Header(); }).frame_id);
    }
    if (calib.T_B_C) rig_.T_B_C = *calib.T_B_C;
    else if (const auto T = tree.Lookup(o_.base_frame, camera_frame_)) rig_.T_B_C = *T;
    else throw missing("the image's header frame_id", camera_frame_, "T_B_C");
    std::vector<double> D;
    if (!c.camera_info.topic.empty()) {
      const std::vector<MessageRef> info = bags_.Index(c.camera_info.topic);
      if (!info.empty()) {
        const auto m = Read(info.front(), c.camera_info.topic, ReadCameraInfo);
        CameraIntrinsics K;
        K.width = static_cast<int>(m.width);
        K.height = static_cast<int>(m.height);
        K.fx = m.K[0];
        K.fy = m.K[4];
        K.cx = m.K[2];
        K.cy = m.K[5];
        if (!(K.fx > 0 && K.fy > 0 && K.width > 0 && K.height > 0))
          throw InputError(bags_.path(info.front()), bags_.Where(info.front(), c.camera_info.topic), "K",
                           "no valid intrinsics (fx, fy, width, height must be positive): supply camera in --calib");
        rig_.camera = K;
        D.assign(m.D.begin(), m.D.end());
        if (!m.distortion_model.empty() && m.distortion_model != "plumb_bob" && m.distortion_model != "rational_polynomial" &&
            std::any_of(D.begin(), D.end(), [](double d) { return d != 0; }))
          throw InputError(bags_.path(info.front()), bags_.Where(info.front(), c.camera_info.topic), "distortion_model",
                           "'" + m.distortion_model + "' is not supported (plumb_bob, rational_polynomial)");
      }
    }
    if (calib.camera) rig_.camera = calib.camera;
    if (calib.D) D = *calib.D;
    if (!rig_.camera)
      throw InputError(bags_.paths().front(), "", "camera",
                       fmt::format("images on {} but no sensor_msgs/CameraInfo: supply camera {{width, height, fx, fy, cx, cy}} "
                                   "in a --calib FILE.yaml, or name it with --camera-info-topic", image_topic_));
    if (std::any_of(D.begin(), D.end(), [](double d) { return d != 0; })) {
      // The pipeline's camera is a pinhole: undistort each image once (a remap through maps built
      // here), so that every feature and projection downstream is in the pinhole model.
      const CameraIntrinsics& K = *rig_.camera;
      const cv::Matx33d Km(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
      cv::initUndistortRectifyMap(Km, D, cv::Mat(), Km, cv::Size(K.width, K.height), CV_32FC1, map_x_, map_y_);
      undistort_ = true;
    }
  }

  void IndexImages() {
    images_ = bags_.Index(image_topic_);
    for (MessageRef& ref : images_) ref.stamp_ns = Read(ref, image_topic_, [](WireReader& r) { return r.Header(); }).stamp_ns;
    std::vector<size_t> order(images_.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return images_[a].stamp_ns < images_[b].stamp_ns; });
    // Each frame takes the image whose stamp is nearest its start, within the match window.
    const int64_t window = static_cast<int64_t>(std::llround(o_.image_match_fraction * static_cast<double>(period_ns_)));
    size_t j = 0;
    std::vector<bool> used(images_.size(), false);
    for (Frame& f : frames_) {
      while (j + 1 < order.size() && std::llabs(images_[order[j + 1]].stamp_ns - f.t0_ns) <= std::llabs(images_[order[j]].stamp_ns - f.t0_ns))
        ++j;
      if (!order.empty() && std::llabs(images_[order[j]].stamp_ns - f.t0_ns) <= window) {
        f.image = static_cast<int>(order[j]);
        used[order[j]] = true;
        ++frames_with_image_;
      }
    }
    images_without_frame_ = static_cast<int>(std::count(used.begin(), used.end(), false));
  }

  cv::Mat LoadImage(const MessageRef& ref) const {
    const std::string where = bags_.Where(ref, image_topic_);
    cv::Mat bgr;
    if (bags_.stats().at(image_topic_).type == kImage) {
      const auto m = Read(ref, image_topic_, ReadImage);
      int type, code = -1;
      if (m.encoding == "bgr8") type = CV_8UC3;
      else if (m.encoding == "rgb8") type = CV_8UC3, code = cv::COLOR_RGB2BGR;
      else if (m.encoding == "mono8") type = CV_8UC1, code = cv::COLOR_GRAY2BGR;
      else
        throw InputError(bags_.path(ref), where, "encoding", "image encoding '" + m.encoding + "' is not supported (bgr8, rgb8, mono8)");
      const size_t row = static_cast<size_t>(m.width) * (type == CV_8UC3 ? 3 : 1);
      if (m.step < row || m.data.size() < static_cast<size_t>(m.step) * m.height)
        throw InputError(bags_.path(ref), where, "data", fmt::format("{}×{} {} needs {} bytes, data has {}", m.width, m.height,
                                                                     m.encoding, static_cast<size_t>(m.step) * m.height, m.data.size()));
      const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), type, const_cast<uint8_t*>(m.data.data()), m.step);
      if (code >= 0) cv::cvtColor(view, bgr, code);
      else bgr = view.clone();
    } else {
      const auto m = Read(ref, image_topic_, ReadCompressedImage);
      if (m.format.find("jpeg") == std::string::npos && m.format.find("png") == std::string::npos && !m.format.empty())
        throw InputError(bags_.path(ref), where, "format", "compressed format '" + m.format + "' is not supported (jpeg, png)");
      bgr = cv::imdecode(m.data, cv::IMREAD_COLOR);
      if (bgr.empty()) throw InputError(bags_.path(ref), where, "data", "not a decodable jpeg or png image (corrupt?)");
    }
    const CameraIntrinsics& K = *rig_.camera;
    if (bgr.cols != K.width || bgr.rows != K.height)
      throw InputError(bags_.path(ref), where, "width", fmt::format("image is {}×{}, the camera info says {}×{}", bgr.cols, bgr.rows,
                                                                    K.width, K.height));
    if (undistort_) {
      cv::Mat out;
      cv::remap(bgr, out, map_x_, map_y_, cv::INTER_LINEAR);
      return out;
    }
    return bgr;
  }

  // A message decoded by `read` (io/ros_messages.hpp); its errors name file, topic and message.
  template <class F>
  std::invoke_result_t<F, WireReader&> Read(const MessageRef& ref, const std::string& topic, F read) const {
    const std::vector<uint8_t> raw = bags_.Raw(ref, topic);
    try {
      WireReader r(raw, bags_.wire());
      return read(r);
    } catch (const MessageError& e) {
      throw InputError(bags_.path(ref), bags_.Where(ref, topic), e.field, e.what);
    }
  }

  std::unique_ptr<Recording> owned_;
  Recording& bags_;
  BagOptions o_;
  std::string lidar_topic_, image_topic_, pose_topic_, lidar_type_, lidar_frame_, camera_frame_;
  TfTree tf_;   // /tf_static and the first /tf edges
  std::string imu_topic_, imu_frame_, imu_units_;
  std::vector<odometry::ImuSample> imu_;
  std::vector<MessageRef> lidar_, images_;
  std::vector<Frame> frames_;
  int64_t period_ns_ = kDefaultPeriod_ns, origin_ns_ = 0;
  PoseStream poses_;
  pipeline::SensorRig rig_;
  bool undistort_ = false;
  cv::Mat map_x_, map_y_;
  int frames_with_image_ = 0, images_without_frame_ = 0;
  size_t points_dropped_ = 0;
};


std::unique_ptr<Recording> OpenRecording(const std::vector<std::string>& paths) {
  if (paths.empty()) throw InputError("", "", "", "no input given");
  if (std::all_of(paths.begin(), paths.end(), [](const std::string& p) { return IsRos1BagPath(p); })) return OpenRos1Bags(paths);
  if (paths.size() == 1 && IsRos2Path(paths.front())) return OpenRos2(paths.front());
  throw InputError(paths.front(), "", "", "not a recording: .bag files of one ROS 1 recording, or one rosbag2 directory, .mcap or .db3 file");
}

}  // namespace

bool IsRos1BagPath(const std::string& path) {
  return path.size() > 4 && path.compare(path.size() - 4, 4, ".bag") == 0 && !fs::is_directory(path);
}
bool IsBagPath(const std::string& path) { return IsRos1BagPath(path) || IsRos2Path(path); }

std::unique_ptr<FrameSource> OpenBags(const std::vector<std::string>& bags, const BagOptions& options) {
  return std::make_unique<RecordingSource>(OpenRecording(bags), options);
}

std::string BagInfo(const std::vector<std::string>& paths, const BagOptions& o) {
  const std::unique_ptr<Recording> recording = OpenRecording(paths);
  const Recording& bags = *recording;
  std::string s = bags.Describe();
  int64_t begin = std::numeric_limits<int64_t>::max(), end = std::numeric_limits<int64_t>::min();
  for (const auto& [t, st] : bags.stats())
    if (st.count) begin = std::min(begin, st.begin_ns), end = std::max(end, st.end_ns);
  if (begin <= end)
    s += fmt::format("record time: {} … {} ({:.3f} s)\n", AbsoluteTimeText(begin, 0), AbsoluteTimeText(end, 0),
                     static_cast<double>(end - begin) / 1e9);
  s += "topics:\n";
  for (const auto& [topic, st] : bags.stats()) {
    const double span = st.count > 1 ? static_cast<double>(st.end_ns - st.begin_ns) / 1e9 : 0;
    s += fmt::format("  {:<36} {:<34} {:>7} msgs", topic, st.recorded, st.count);
    if (span > 0) s += fmt::format("  {:8.2f} Hz", static_cast<double>(st.count - 1) / span);
    s += "\n";
  }
  const Choices c = ChooseTopics(bags, o);
  s += "run would take:\n";
  auto line = [&](const char* role, const Choice& ch, const char* none) {
    if (!ch.topic.empty()) s += fmt::format("  {:<12} {} ({})\n", role, ch.topic, bags.stats().at(ch.topic).type);
    else if (!ch.error.empty()) s += fmt::format("  {:<12} — error: {}\n", role, ch.error);
    else s += fmt::format("  {:<12} — {}\n", role, none);
    for (const auto& n : ch.notes) s += fmt::format("  {:<12}   {}\n", "", n);
  };
  line("lidar", c.lidar, "none");
  line("image", c.image, "none (lidar only)");
  line("camera info", c.camera_info, c.image.topic.empty() ? "none (no images)" : "none: intrinsics needed from --calib");
  line("poses", c.poses, "none: run uses the lidar odometry");
  line("imu", c.imu, "none");
  const bool has_static = bags.stats().count("/tf_static") > 0;
  s += fmt::format("  {:<12} {}\n", "extrinsics",
                   has_static ? fmt::format("/tf_static ({} → the sensors' header frame ids)", o.base_frame)
                              : "no /tf_static: from /tf, or T_B_L / T_B_C in --calib");
  std::set<std::string> taken = {c.lidar.topic, c.image.topic, c.camera_info.topic, c.poses.topic, c.imu.topic, "/tf_static", "/tf"};
  for (const auto& [topic, st] : bags.stats())
    if (!taken.count(topic) && !LidarType(st) && st.type != kImage && st.type != kCompressedImage && st.type != kCameraInfo &&
        st.type != kOdometry && st.type != kPoseStamped)
      s += fmt::format("  not used     {} ({}): not an input of run\n", topic, st.type);
  // Where the stream starts and ends, by the lidar's stamps (what `run` indexes frames by).
  if (!c.lidar.topic.empty()) {
    try {
      RecordingSource src(OpenRecording(paths), o);
      const auto [a, b] = src.Span(0);
      const auto [y, z] = src.Span(src.size() - 1);
      s += fmt::format("lidar frames: {} by header stamp, {} … {} ({:.3f} s), {:.2f} Hz\n", src.size(),
                       AbsoluteTimeText(src.time_origin_ns(), a), AbsoluteTimeText(src.time_origin_ns(), z), z - a,
                       src.frame_rate_hz());
      (void)b;
      (void)y;
    } catch (const std::exception& e) {
      s += fmt::format("run would stop: {}\n", e.what());
    }
  }
  return s;
}

}  // namespace lidvel::io
