// ROS 1 bags as a FrameSource, and `lidvel info`. One of the two files that include ROS headers
// (with io/result_bag.cpp): Debian's rosbag_storage reads the bag (chunks, compression, index);
// roscpp_serialization and the message packages deserialize the standard messages. The Livox
// CustomMsg has no Debian package: it is read here against its definition (src/io/livox_msg/),
// whose MD5 the bag's connection header must carry.
#include <bzlib.h>
#include <roslz4/lz4s.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "io/files.hpp"
#include "io/frame_source.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

namespace {

// genmsg's MD5 of livox_ros_driver{,2}/CustomMsg (src/io/livox_msg/CustomMsg.msg); the tests
// recompute it from the .msg text with genmsg.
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

int64_t StampNs(uint32_t sec, uint32_t nsec) { return static_cast<int64_t>(sec) * kNsPerS + nsec; }
int64_t StampNs(const ros::Time& t) { return StampNs(t.sec, t.nsec); }

// A failure inside one message: the field at fault; the caller adds bag, topic and index.
struct MessageError {
  std::string field, what;
};

// Little-endian reads of a serialized message (ROS 1 serialization is little-endian, packed).
class Bytes {
 public:
  explicit Bytes(const std::vector<uint8_t>& b) : b_(b) {}
  template <class T>
  T Get(const char* field) {
    Need(sizeof(T), field);
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string String(const char* field) {
    const uint32_t n = Get<uint32_t>(field);
    Need(n, field);
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  void Skip(size_t n, const char* field) {
    Need(n, field);
    pos_ += n;
  }
  const uint8_t* Here() const { return b_.data() + pos_; }
  size_t left() const { return b_.size() - pos_; }

 private:
  void Need(size_t n, const char* field) const {
    if (b_.size() - pos_ < n)
      throw MessageError{field, fmt::format("message ends at byte {} where {} more bytes were expected (truncated)", b_.size(), n)};
  }
  const std::vector<uint8_t>& b_;
  size_t pos_ = 0;
};

// roscpp's generated deserializers resize a vector to the length the message claims before they
// check the bytes are there (fuzz/fuzz_bag: a 60-byte TFMessage claiming 2·10⁹ transforms). Each
// message type lidvel instantiates whose layout holds variable-length arrays is walked here first,
// every length checked against the bytes that remain.
void CheckArrayLengths(const std::string& type, const std::vector<uint8_t>& raw) {
  Bytes r(raw);
  const auto header = [&]() {
    r.Skip(12, "header");
    r.String("header.frame_id");
  };
  const auto array = [&](size_t element, const char* field) {
    const uint32_t n = r.Get<uint32_t>(field);
    if (element > 0 && n > r.left() / element)
      throw MessageError{field, fmt::format("{} elements of {} bytes claimed, {} bytes left", n, element, r.left())};
    return n;
  };
  if (type == "tf2_msgs/TFMessage") {
    const uint32_t n = array(12 + 4 + 4 + 56, "transforms");
    for (uint32_t k = 0; k < n; ++k) {
      header();
      r.String("child_frame_id");
      r.Skip(56, "transform");
    }
  } else if (type == "sensor_msgs/Image") {
    header();
    r.Skip(8, "height");
    r.String("encoding");
    r.Skip(5, "step");
    r.Skip(array(1, "data"), "data");
  } else if (type == "sensor_msgs/CompressedImage") {
    header();
    r.String("format");
    r.Skip(array(1, "data"), "data");
  } else if (type == "sensor_msgs/CameraInfo") {
    header();
    r.Skip(8, "height");
    r.String("distortion_model");
    r.Skip(8 * size_t{array(8, "D")}, "D");
  } else if (type == "sensor_msgs/PointCloud2") {
    header();
    r.Skip(8, "height");
    const uint32_t n = array(4 + 4 + 1 + 4, "fields");
    for (uint32_t k = 0; k < n; ++k) {
      r.String("fields.name");
      r.Skip(9, "fields");
    }
    r.Skip(9, "point_step");
    r.Skip(array(1, "data"), "data");
  }
}

std::vector<uint8_t> RawBytes(const rosbag::MessageInstance& m) {
  std::vector<uint8_t> buf(m.size());
  ros::serialization::OStream os(buf.data(), static_cast<uint32_t>(buf.size()));
  m.write(os);
  return buf;
}

struct RosHeader {
  int64_t stamp_ns = 0;
  std::string frame_id;
};
RosHeader ReadHeader(Bytes& r) {
  RosHeader h;
  r.Get<uint32_t>("header.seq");
  const uint32_t sec = r.Get<uint32_t>("header.stamp");
  const uint32_t nsec = r.Get<uint32_t>("header.stamp");
  h.stamp_ns = StampNs(sec, nsec);
  h.frame_id = r.String("header.frame_id");
  return h;
}

// One lidar message decoded: its start (ns since the epoch) and points with times since it.
struct LidarScan {
  RosHeader header;
  int64_t t0_ns = 0;
  int64_t last_point_ns = 0;   // the latest point's time since t0
  PointCloud cloud;
  std::vector<uint32_t> index;   // filled only when points were dropped (tag filter)
  size_t dropped = 0;
};

// livox_ros_driver/CustomMsg: Header header, uint64 timebase (ns), uint32 point_num, uint8
// lidar_id, uint8[3] rsvd, CustomPoint[] points {uint32 offset_time (ns since timebase), float32
// x y z, uint8 reflectivity, tag, line}: 19 packed bytes a point.
LidarScan DecodeLivox(const std::vector<uint8_t>& bytes, bool with_points, unsigned tag_mask) {
  Bytes r(bytes);
  LidarScan s;
  s.header = ReadHeader(r);
  const uint64_t timebase = r.Get<uint64_t>("timebase");
  const uint32_t point_num = r.Get<uint32_t>("point_num");
  r.Get<uint8_t>("lidar_id");
  r.Skip(3, "rsvd");
  const uint32_t n = r.Get<uint32_t>("points");
  if (n != point_num) throw MessageError{"point_num", fmt::format("point_num {} but {} points in the message", point_num, n)};
  constexpr size_t kPointBytes = 19;
  if (r.left() < static_cast<size_t>(n) * kPointBytes)
    throw MessageError{"points", fmt::format("{} points need {} bytes, the message has {} left (truncated)", n,
                                             static_cast<size_t>(n) * kPointBytes, r.left())};
  // Drivers set timebase to the first point's time; a zero timebase (some replays) falls back to the stamp.
  if (timebase > (uint64_t{1} << 62)) throw MessageError{"timebase", fmt::format("{} ns is no time (after the year 2116)", timebase)};
  s.t0_ns = timebase != 0 ? static_cast<int64_t>(timebase) : s.header.stamp_ns;
  if (with_points) s.cloud.reserve(n);
  uint32_t prev = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t offset = r.Get<uint32_t>("points.offset_time");
    float xyz[3];
    for (float& c : xyz) c = r.Get<float>("points.x");
    const uint8_t reflectivity = r.Get<uint8_t>("points.reflectivity");
    const uint8_t tag = r.Get<uint8_t>("points.tag");
    const uint8_t line = r.Get<uint8_t>("points.line");
    if (offset < prev)
      throw MessageError{fmt::format("points[{}].offset_time", i),
                         fmt::format("{} ns is before the previous point's {} ns (out of order)", offset, prev)};
    prev = offset;
    s.last_point_ns = std::max<int64_t>(s.last_point_ns, offset);
    if (!with_points) continue;
    if ((tag & tag_mask) != 0) {
      ++s.dropped;
      continue;
    }
    if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2]))
      throw MessageError{fmt::format("points[{}].x", i), "non-finite coordinate"};
    KeepPoint(s.cloud, s.index, i, Vec3(xyz[0], xyz[1], xyz[2]), static_cast<float>(reflectivity), static_cast<double>(offset) / 1e9, line);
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

double FieldValue(const uint8_t* p, uint8_t datatype) {
  switch (datatype) {
    case sensor_msgs::PointField::INT8: return static_cast<double>(*reinterpret_cast<const int8_t*>(p));
    case sensor_msgs::PointField::UINT8: return static_cast<double>(*p);
    case sensor_msgs::PointField::INT16: { int16_t v; std::memcpy(&v, p, 2); return v; }
    case sensor_msgs::PointField::UINT16: { uint16_t v; std::memcpy(&v, p, 2); return v; }
    case sensor_msgs::PointField::INT32: { int32_t v; std::memcpy(&v, p, 4); return v; }
    case sensor_msgs::PointField::UINT32: { uint32_t v; std::memcpy(&v, p, 4); return v; }
    case sensor_msgs::PointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
    default: { double v; std::memcpy(&v, p, 8); return v; }
  }
}
size_t FieldSize(uint8_t datatype) {
  switch (datatype) {
    case sensor_msgs::PointField::INT8: case sensor_msgs::PointField::UINT8: return 1;
    case sensor_msgs::PointField::INT16: case sensor_msgs::PointField::UINT16: return 2;
    case sensor_msgs::PointField::FLOAT64: return 8;
    default: return 4;
  }
}
const char* FieldTypeName(uint8_t datatype) {
  static const char* names[] = {"?", "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return datatype <= 8 ? names[datatype] : "?";
}

LidarScan DecodePointCloud2(const sensor_msgs::PointCloud2& m, bool with_points) {
  LidarScan s;
  s.header.stamp_ns = StampNs(m.header.stamp);
  s.header.frame_id = m.header.frame_id;
  if (m.is_bigendian) throw MessageError{"is_bigendian", "big-endian point clouds are not supported"};
  const sensor_msgs::PointField* f_xyz[3] = {nullptr, nullptr, nullptr};
  const sensor_msgs::PointField *f_int = nullptr, *f_time = nullptr, *f_line = nullptr;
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
    if (!f_xyz[a] || (f_xyz[a]->datatype != sensor_msgs::PointField::FLOAT32 && f_xyz[a]->datatype != sensor_msgs::PointField::FLOAT64))
      throw MessageError{"fields", fmt::format("no float x, y and z fields (found: {})", found)};
  TimeKind kind;
  if (!f_time) {
    throw MessageError{"fields", fmt::format("no per-point time field (found: {}); known: timestamp float64 (absolute ns or s), "
                                             "offset_time uint32 ns, t uint32 ns, time float32 s", found)};
  } else if (f_time->name == "timestamp" && f_time->datatype == sensor_msgs::PointField::FLOAT64) {
    kind = TimeKind::kAbsNs;   // refined below from the value range
  } else if ((f_time->name == "offset_time" || f_time->name == "t") && f_time->datatype == sensor_msgs::PointField::UINT32) {
    kind = TimeKind::kRelNs;
  } else if (f_time->name == "time" && f_time->datatype == sensor_msgs::PointField::FLOAT32) {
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

// What the bags hold, per topic, over all files.
struct TopicStat {
  std::string type, md5;
  size_t count = 0;
  ros::Time begin = ros::TIME_MAX, end = ros::TIME_MIN;   // record times
};

// A message of a topic: which bag, its position in that bag's topic, the instance to read it.
struct MessageRef {
  size_t bag = 0;
  size_t index = 0;
  int64_t stamp_ns = 0;
  size_t instance = 0;   // into BagSet::instances
};

// The record structure of a ROS 1 bag (format 2.0: "#ROSBAG V2.0\n", then records of
// <header_len u32><header: fields <len u32>name=value><data_len u32><data>), checked before
// rosbag_storage opens the file: Debian's rosbag trusts every length and offset (fuzz/fuzz_bag
// found a record claiming a 3 GB header in a 22 kB file, and index offsets that made it read past
// a chunk). Checked: every record and header field fits where it is; the bag header's index
// position lies in the file; each chunk's content (decompressed: none, bz2, lz4) is whole records
// of its declared size; every index entry points at a record start inside the chunk before it;
// every chunk info points at a chunk; a connection's data is a field list.
class BagStructure {
 public:
  explicit BagStructure(std::string path) : path_(std::move(path)) {}

  // Streams the file (records read one at a time; only chunk, index and connection data held).
  void Check() {
    std::ifstream in(path_, std::ios::binary);
    const uint64_t size = fs::file_size(path_);
    char magic[13] = {};
    in.read(magic, sizeof magic);
    if (in.gcount() != 13 || std::string(magic, 13) != "#ROSBAG V2.0\n")
      throw InputError(path_, "", "version", "not a ROS 1 bag of format 2.0 (no '#ROSBAG V2.0' line)");
    std::vector<uint64_t> chunk_info_pos;
    std::string buf;
    for (uint64_t at = 13; at < size;) {
      const std::string where = fmt::format("record at byte {}", at);
      // The record's two lengths and header, then its data when it is checked.
      auto read = [&](uint64_t pos, uint64_t n, const char* field) {
        buf.resize(n);
        in.seekg(static_cast<std::streamoff>(pos));
        in.read(buf.data(), static_cast<std::streamsize>(n));
        if (static_cast<uint64_t>(in.gcount()) != n) throw Fail(where, field, std::string("the file ends inside a record") + kTruncated);
      };
      read(at, 4, "header_len");
      const uint64_t hl = Le32(buf.data());
      if (hl > size - at - 4 || size - at - 4 - hl < 4)
        throw Fail(where, "header_len", fmt::format("{} bytes: beyond the end of the file{}", hl, kTruncated));
      read(at + 4, hl + 4, "header");
      Record r;
      r.where = where;
      r.fields = Fields(buf.data(), hl, where);
      r.data_len = Le32(buf.data() + hl);
      if (r.data_len > size - at - 8 - hl)
        throw Fail(where, "data_len", fmt::format("{} bytes: beyond the end of the file{}", r.data_len, kTruncated));
      r.end = at + 8 + hl + r.data_len;
      const char op = Op(r);
      if (op == 0x04 || op == 0x05 || op == 0x06 || op == 0x07) {
        read(at + 8 + hl, r.data_len, "data");
        r.data = buf.data();
      }
      if (op == 0x03) {
        if (U(r, "index_pos", 8) > size)
          throw Fail(where, "index_pos", fmt::format("{} is beyond the end of the file ({} bytes){}", U(r, "index_pos", 8), size, kTruncated));
      } else if (op == 0x05) {
        chunks_.insert(at);
        CheckChunk(r);
      } else if (op == 0x04) {
        CheckIndex(r);
      } else if (op == 0x06) {
        chunk_info_pos.push_back(U(r, "chunk_pos", 8));
        if (r.data_len != 8 * U(r, "count", 4)) throw Fail(where, "count", "does not match the data length");
      } else if (op == 0x07) {
        Fields(r.data, r.data_len, where);
      }
      at = r.end;
    }
    for (uint64_t pos : chunk_info_pos)
      if (!chunks_.count(pos)) throw Fail("chunk info", "chunk_pos", fmt::format("{} is not the start of a chunk", pos));
  }

 private:
  static constexpr const char* kTruncated = " (truncated? a recording cut short may be repaired with `rosbag reindex`)";
  struct Record {
    std::map<std::string, std::string> fields;
    const char* data = nullptr;
    uint64_t data_len = 0, end = 0;
    std::string where;
  };

  InputError Fail(const std::string& where, const std::string& field, const std::string& what) const {
    return InputError(path_, where, field, what);
  }
  static uint32_t Le32(const char* p) {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }
  std::map<std::string, std::string> Fields(const char* p, uint64_t n, const std::string& where) const {
    std::map<std::string, std::string> f;
    for (uint64_t k = 0; k < n;) {
      if (n - k < 4) throw Fail(where, "header", "a field length runs past the header");
      const uint32_t len = Le32(p + k);
      if (len > n - k - 4) throw Fail(where, "header", fmt::format("a field of {} bytes runs past the header", len));
      const std::string field(p + k + 4, len);
      const size_t eq = field.find('=');
      if (eq == std::string::npos) throw Fail(where, "header", "a field without '='");
      f[field.substr(0, eq)] = field.substr(eq + 1);
      k += 4 + len;
    }
    return f;
  }
  // A record inside a chunk's content.
  Record ReadRecord(const std::string& buf, uint64_t at, const std::string& where) const {
    if (buf.size() - at < 4) throw Fail(where, "header_len", "the chunk ends inside a record");
    const uint64_t hl = Le32(buf.data() + at);
    if (hl > buf.size() - at - 4 || buf.size() - at - 4 - hl < 4)
      throw Fail(where, "header_len", fmt::format("{} bytes: beyond the end of the chunk", hl));
    Record r;
    r.where = where;
    r.fields = Fields(buf.data() + at + 4, hl, where);
    r.data_len = Le32(buf.data() + at + 4 + hl);
    if (r.data_len > buf.size() - at - 8 - hl) throw Fail(where, "data_len", fmt::format("{} bytes: beyond the end of the chunk", r.data_len));
    r.data = buf.data() + at + 8 + hl;
    r.end = at + 8 + hl + r.data_len;
    return r;
  }
  char Op(const Record& r) const {
    const auto it = r.fields.find("op");
    if (it == r.fields.end() || it->second.size() != 1) throw Fail(r.where, "op", "missing or not one byte");
    return it->second[0];
  }
  uint64_t U(const Record& r, const char* name, size_t bytes) const {
    const auto it = r.fields.find(name);
    if (it == r.fields.end() || it->second.size() != bytes) throw Fail(r.where, name, "missing or of the wrong size");
    uint64_t v = 0;
    std::memcpy(&v, it->second.data(), bytes);
    return v;
  }
  void CheckChunk(const Record& r) {
    const auto c = r.fields.find("compression");
    if (c == r.fields.end()) throw Fail(r.where, "compression", "missing");
    const uint64_t raw_size = U(r, "size", 4);
    if (raw_size > (uint64_t{1} << 30)) throw Fail(r.where, "size", fmt::format("an uncompressed chunk of {} bytes", raw_size));
    std::string raw;
    if (c->second == "none") {
      raw.assign(r.data, r.data_len);
    } else if (c->second == "bz2" || c->second == "lz4") {
      raw.resize(raw_size);
      unsigned int out = static_cast<unsigned int>(raw_size);
      std::string in(r.data, r.data_len);
      const bool ok = c->second == "bz2" ? BZ2_bzBuffToBuffDecompress(raw.data(), &out, in.data(), static_cast<unsigned int>(in.size()), 0, 0) == BZ_OK
                                         : roslz4_buffToBuffDecompress(in.data(), static_cast<unsigned int>(in.size()), raw.data(), &out) == ROSLZ4_OK;
      if (!ok) throw Fail(r.where, "data", c->second + " data that does not decompress to the chunk's size");
      raw.resize(out);
    } else {
      throw Fail(r.where, "compression", "'" + c->second + "' (known: none, bz2, lz4)");
    }
    if (raw.size() != raw_size) throw Fail(r.where, "size", fmt::format("{} bytes declared, {} found", raw_size, raw.size()));
    starts_.clear();
    for (uint64_t at = 0; at < raw.size();) {
      const Record m = ReadRecord(raw, at, r.where + fmt::format(", inner record at byte {}", at));
      const char op = Op(m);
      if (op != 0x02 && op != 0x07) throw Fail(m.where, "op", "a chunk holds messages and connections only");
      if (op == 0x07) Fields(m.data, m.data_len, m.where);
      starts_.insert(static_cast<uint32_t>(at));
      at = m.end;
    }
  }
  void CheckIndex(const Record& r) const {
    const uint64_t count = U(r, "count", 4);
    if (r.data_len != 12 * count) throw Fail(r.where, "count", "does not match the data length");
    for (uint64_t k = 0; k < count; ++k)
      if (!starts_.count(Le32(r.data + 12 * k + 8))) throw Fail(r.where, "offset", "an index entry points at no record of its chunk");
  }

  std::string path_;
  std::set<uint64_t> chunks_;
  std::set<uint32_t> starts_;   // record starts in the last chunk's content
};

void CheckBagStructure(const std::string& path) { BagStructure(path).Check(); }

class BagSet {
 public:
  explicit BagSet(std::vector<std::string> paths) : paths_(std::move(paths)) {
    std::sort(paths_.begin(), paths_.end());
    for (const std::string& p : paths_) {
      if (!fs::exists(p)) throw InputError(p, "", "", "bag file does not exist");
      CheckRegularFile(p, "", "bag");
      CheckBagStructure(p);
      auto bag = std::make_unique<rosbag::Bag>();
      try {
        bag->open(p, rosbag::bagmode::Read);
      } catch (const rosbag::BagUnindexedException& e) {
        throw InputError(p, "", "", std::string("the bag has no index (recording interrupted?): run `rosbag reindex ") + p + "` first");
      } catch (const std::exception& e) {
        throw InputError(p, "", "", std::string("not a readable ROS 1 bag (truncated or corrupt?): ") + e.what() +
                                        " (a recording cut short may be repaired with `rosbag reindex`)");
      }
      bags_.push_back(std::move(bag));
    }
    for (size_t b = 0; b < bags_.size(); ++b) {
      try {
        rosbag::View view(*bags_[b]);
        for (const rosbag::ConnectionInfo* c : view.getConnections()) {
          TopicStat& s = stats_[c->topic];
          if (!s.type.empty() && (s.type != c->datatype || s.md5 != c->md5sum))
            throw InputError(paths_[b], "topic " + c->topic, "type",
                             fmt::format("{} here but {} in another bag of the recording", c->datatype, s.type));
          s.type = c->datatype;
          s.md5 = c->md5sum;
        }
        for (auto& [topic, s] : stats_) {
          rosbag::View tv(*bags_[b], rosbag::TopicQuery(topic));
          if (tv.size() == 0) continue;
          s.count += tv.size();
          s.begin = std::min(s.begin, tv.getBeginTime());
          s.end = std::max(s.end, tv.getEndTime());
        }
      } catch (const rosbag::BagException& e) {
        throw InputError(paths_[b], "", "", std::string("cannot read the bag's index (truncated or corrupt?): ") + e.what());
      }
    }
  }
  const std::vector<std::string>& paths() const { return paths_; }
  const std::map<std::string, TopicStat>& stats() const { return stats_; }
  std::string Where(const MessageRef& m, const std::string& topic) const {
    return fmt::format("topic {} message {}", topic, m.index);
  }

  // Every message of a topic in every bag, in record order within a bag; `stamp` reads its stamp.
  template <class StampFn>
  std::vector<MessageRef> Index(const std::string& topic, StampFn stamp) {
    std::vector<MessageRef> out;
    for (size_t b = 0; b < bags_.size(); ++b) {
      size_t i = 0;
      try {
        rosbag::View view(*bags_[b], rosbag::TopicQuery(topic));
        for (const rosbag::MessageInstance& m : view) {
          MessageRef ref{b, i, 0, instances_.size()};
          instances_.push_back(m);
          try {
            ref.stamp_ns = stamp(m);
          } catch (const MessageError& e) {
            throw InputError(paths_[b], Where(ref, topic), e.field, e.what);
          }
          out.push_back(ref);
          ++i;
        }
      } catch (const rosbag::BagException& e) {
        throw InputError(paths_[b], fmt::format("topic {} message {}", topic, i), "",
                         std::string("cannot read the message (truncated or corrupt bag?): ") + e.what());
      }
    }
    return out;
  }
  const rosbag::MessageInstance& instance(const MessageRef& r) const { return instances_[r.instance]; }
  const std::string& path(const MessageRef& r) const { return paths_[r.bag]; }

  // Reads one message; rosbag errors (a truncated chunk) become InputErrors naming it.
  std::vector<uint8_t> Raw(const MessageRef& r, const std::string& topic) const {
    try {
      return RawBytes(instance(r));
    } catch (const std::exception& e) {
      throw InputError(path(r), Where(r, topic), "", std::string("cannot read the message (truncated or corrupt bag?): ") + e.what());
    }
  }
  template <class T>
  boost::shared_ptr<T> Instantiate(const MessageRef& r, const std::string& topic) const {
    boost::shared_ptr<T> m;
    try {
      if (instance(r).getDataType() == ros::message_traits::DataType<T>::value()) CheckArrayLengths(instance(r).getDataType(), Raw(r, topic));
    } catch (const MessageError& e) {
      throw InputError(path(r), Where(r, topic), e.field, e.what);
    }
    try {
      m = instance(r).instantiate<T>();
    } catch (const std::exception& e) {
      throw InputError(path(r), Where(r, topic), "", std::string("cannot read the message (truncated or corrupt bag?): ") + e.what());
    }
    if (!m)
      throw InputError(path(r), Where(r, topic), "type", fmt::format("is {} (MD5 {}), expected {}", instance(r).getDataType(),
                                                                      instance(r).getMD5Sum(),
                                                                      ros::message_traits::DataType<T>::value()));
    return m;
  }

 private:
  std::vector<std::string> paths_;
  std::vector<std::unique_ptr<rosbag::Bag>> bags_;
  std::map<std::string, TopicStat> stats_;
  std::vector<rosbag::MessageInstance> instances_;
};

// Topic choice for one role: by type when unambiguous, else the named topic. `notes` says why
// every other topic was not taken (for `info`).
struct Choice {
  std::string topic;   // empty: none
  std::string error;   // non-empty: run cannot proceed for this role
  std::vector<std::string> notes;
};

bool LidarType(const TopicStat& s) { return kLivoxTypes.count(s.type) || s.type == kPointCloud2; }

Choice Choose(const BagSet& bags, const std::string& role, const std::string& option, const std::string& named,
              const std::function<bool(const std::string&, const TopicStat&)>& fits, const std::string& wanted) {
  Choice c;
  std::vector<std::string> candidates;
  for (const auto& [topic, s] : bags.stats()) {
    if (!fits(topic, s)) continue;
    if (kLivoxTypes.count(s.type) && s.md5 != kLivoxMd5) {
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

Choices ChooseTopics(const BagSet& bags, const BagOptions& o) {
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
  void Add(const geometry_msgs::TransformStamped& t) {
    std::string child = Strip(t.child_frame_id), parent = Strip(t.header.frame_id);
    if (edges_.count(child)) return;
    const auto& r = t.transform.rotation;
    const auto& p = t.transform.translation;
    Eigen::Quaterniond q(r.w, r.x, r.y, r.z);
    edges_[child] = {parent, MakePose(Vec3(p.x, p.y, p.z), q.normalized().toRotationMatrix())};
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

class BagSource : public FrameSource {
 public:
  BagSource(const std::vector<std::string>& paths, const BagOptions& o) : bags_(paths), o_(o) {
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
    j["kind"] = "bag";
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
      if (lidar_type_ == kPointCloud2)
        return DecodePointCloud2(*bags_.Instantiate<sensor_msgs::PointCloud2>(ref, lidar_topic_), with_points);
      return DecodeLivox(bags_.Raw(ref, lidar_topic_), with_points, o_.livox_tag_mask);
    } catch (const MessageError& e) {
      throw InputError(bags_.path(ref), bags_.Where(ref, lidar_topic_), e.field, e.what);
    }
  }

  // Frame k is the k-th lidar message by its start stamp (Livox: timebase), never by bag position.
  void IndexLidar() {
    std::vector<int64_t> last_point;
    lidar_ = bags_.Index(lidar_topic_, [&](const rosbag::MessageInstance&) { return int64_t{0}; });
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
    auto add = [&](const MessageRef& ref, const ros::Time& stamp, const geometry_msgs::Pose& p) {
      Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw InputError(bags_.path(ref), bags_.Where(ref, topic), "pose.orientation", fmt::format("quaternion norm {:.6f} is not 1", q.norm()));
      const Vec3 x(p.position.x, p.position.y, p.position.z);
      if (!x.allFinite()) throw InputError(bags_.path(ref), bags_.Where(ref, topic), "pose.position", "non-finite position");
      samples.emplace_back(StampNs(stamp), MakePose(x, q.normalized().toRotationMatrix()));
    };
    const std::vector<MessageRef> refs = bags_.Index(topic, [](const rosbag::MessageInstance&) { return int64_t{0}; });
    for (const MessageRef& ref : refs) {
      if (type == kOdometry) {
        const auto m = bags_.Instantiate<nav_msgs::Odometry>(ref, topic);
        add(ref, m->header.stamp, m->pose.pose);
      } else if (type == kPoseStamped) {
        const auto m = bags_.Instantiate<geometry_msgs::PoseStamped>(ref, topic);
        add(ref, m->header.stamp, m->pose);
      } else {
        const auto m = bags_.Instantiate<tf2_msgs::TFMessage>(ref, topic);
        for (const auto& t : m->transforms) {
          if (TfTree::Strip(t.header.frame_id) != o_.world_frame || TfTree::Strip(t.child_frame_id) != o_.base_frame) continue;
          geometry_msgs::Pose p;
          p.position.x = t.transform.translation.x;
          p.position.y = t.transform.translation.y;
          p.position.z = t.transform.translation.z;
          p.orientation = t.transform.rotation;
          add(ref, t.header.stamp, p);
        }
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
    for (const MessageRef& ref : bags_.Index(topic, [](const rosbag::MessageInstance&) { return int64_t{0}; })) {
      const auto m = bags_.Instantiate<sensor_msgs::Imu>(ref, topic);
      if (!R_B_I) {
        imu_frame_ = TfTree::Strip(m->header.frame_id);
        if (imu_frame_ == lidar_frame_) R_B_I = rig_.T_B_L.linear();
        else if (const auto T = tf_.Lookup(o_.base_frame, imu_frame_)) R_B_I = T->linear();
        else
          throw InputError(bags_.path(ref), bags_.Where(ref, topic), "header.frame_id",
                           fmt::format("no transform {} → {} for the IMU in /tf_static or /tf", o_.base_frame, imu_frame_));
      }
      odometry::ImuSample sm;
      sm.gyro = *R_B_I * Vec3(m->angular_velocity.x, m->angular_velocity.y, m->angular_velocity.z);
      sm.accel = *R_B_I * Vec3(m->linear_acceleration.x, m->linear_acceleration.y, m->linear_acceleration.z);
      if (!sm.gyro.allFinite() || !sm.accel.allFinite())
        throw InputError(bags_.path(ref), bags_.Where(ref, topic), "angular_velocity", "non-finite value");
      raw.emplace_back(StampNs(m->header.stamp), sm);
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
      for (const MessageRef& ref : bags_.Index(topic, [](const rosbag::MessageInstance&) { return int64_t{0}; })) {
        const auto m = bags_.Instantiate<tf2_msgs::TFMessage>(ref, topic);
        for (const auto& t : m->transforms)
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
    const std::vector<MessageRef> first = bags_.Index(image_topic_, [](const rosbag::MessageInstance&) { return int64_t{0}; });
    if (!first.empty()) {
      const std::vector<uint8_t> raw = bags_.Raw(first.front(), image_topic_);
      Bytes r(raw);
      try {
        camera_frame_ = TfTree::Strip(ReadHeader(r).frame_id);
      } catch (const MessageError& e) {
        throw InputError(bags_.path(first.front()), bags_.Where(first.front(), image_topic_), e.field, e.what);
      }
    }
    if (calib.T_B_C) rig_.T_B_C = *calib.T_B_C;
    else if (const auto T = tree.Lookup(o_.base_frame, camera_frame_)) rig_.T_B_C = *T;
    else throw missing("the image's header frame_id", camera_frame_, "T_B_C");
    std::vector<double> D;
    if (!c.camera_info.topic.empty()) {
      const std::vector<MessageRef> info = bags_.Index(c.camera_info.topic, [](const rosbag::MessageInstance&) { return int64_t{0}; });
      if (!info.empty()) {
        const auto m = bags_.Instantiate<sensor_msgs::CameraInfo>(info.front(), c.camera_info.topic);
        CameraIntrinsics K;
        K.width = static_cast<int>(m->width);
        K.height = static_cast<int>(m->height);
        K.fx = m->K[0];
        K.fy = m->K[4];
        K.cx = m->K[2];
        K.cy = m->K[5];
        if (!(K.fx > 0 && K.fy > 0 && K.width > 0 && K.height > 0))
          throw InputError(bags_.path(info.front()), bags_.Where(info.front(), c.camera_info.topic), "K",
                           "no valid intrinsics (fx, fy, width, height must be positive): supply camera in --calib");
        rig_.camera = K;
        D.assign(m->D.begin(), m->D.end());
        if (!m->distortion_model.empty() && m->distortion_model != "plumb_bob" && m->distortion_model != "rational_polynomial" &&
            std::any_of(D.begin(), D.end(), [](double d) { return d != 0; }))
          throw InputError(bags_.path(info.front()), bags_.Where(info.front(), c.camera_info.topic), "distortion_model",
                           "'" + m->distortion_model + "' is not supported (plumb_bob, rational_polynomial)");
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
    images_ = bags_.Index(image_topic_, [&](const rosbag::MessageInstance& m) {
      std::vector<uint8_t> raw = RawBytes(m);
      Bytes r(raw);
      return ReadHeader(r).stamp_ns;
    });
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
      const auto m = bags_.Instantiate<sensor_msgs::Image>(ref, image_topic_);
      int type, code = -1;
      if (m->encoding == "bgr8") type = CV_8UC3;
      else if (m->encoding == "rgb8") type = CV_8UC3, code = cv::COLOR_RGB2BGR;
      else if (m->encoding == "mono8") type = CV_8UC1, code = cv::COLOR_GRAY2BGR;
      else
        throw InputError(bags_.path(ref), where, "encoding", "image encoding '" + m->encoding + "' is not supported (bgr8, rgb8, mono8)");
      const size_t row = static_cast<size_t>(m->width) * (type == CV_8UC3 ? 3 : 1);
      if (m->step < row || m->data.size() < static_cast<size_t>(m->step) * m->height)
        throw InputError(bags_.path(ref), where, "data", fmt::format("{}×{} {} needs {} bytes, data has {}", m->width, m->height,
                                                                     m->encoding, static_cast<size_t>(m->step) * m->height, m->data.size()));
      const cv::Mat view(static_cast<int>(m->height), static_cast<int>(m->width), type, const_cast<uint8_t*>(m->data.data()), m->step);
      if (code >= 0) cv::cvtColor(view, bgr, code);
      else bgr = view.clone();
    } else {
      const auto m = bags_.Instantiate<sensor_msgs::CompressedImage>(ref, image_topic_);
      if (m->format.find("jpeg") == std::string::npos && m->format.find("png") == std::string::npos && !m->format.empty())
        throw InputError(bags_.path(ref), where, "format", "compressed format '" + m->format + "' is not supported (jpeg, png)");
      bgr = cv::imdecode(m->data, cv::IMREAD_COLOR);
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

  BagSet bags_;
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

}  // namespace

bool IsBagPath(const std::string& path) { return path.size() > 4 && path.compare(path.size() - 4, 4, ".bag") == 0 && !fs::is_directory(path); }

std::unique_ptr<FrameSource> OpenBags(const std::vector<std::string>& bags, const BagOptions& options) {
  return std::make_unique<BagSource>(bags, options);
}

std::string BagInfo(const std::vector<std::string>& paths, const BagOptions& o) {
  BagSet bags(paths);
  std::string s;
  for (const std::string& p : bags.paths()) s += fmt::format("bag: {} ({:.1f} MB)\n", p, static_cast<double>(fs::file_size(p)) / 1e6);
  ros::Time begin = ros::TIME_MAX, end = ros::TIME_MIN;
  for (const auto& [t, st] : bags.stats())
    if (st.count) begin = std::min(begin, st.begin), end = std::max(end, st.end);
  if (begin <= end)
    s += fmt::format("record time: {} … {} ({:.3f} s)\n", AbsoluteTimeText(StampNs(begin), 0), AbsoluteTimeText(StampNs(end), 0),
                     (end - begin).toSec());
  s += "topics:\n";
  for (const auto& [topic, st] : bags.stats()) {
    const double span = st.count > 1 ? (st.end - st.begin).toSec() : 0;
    s += fmt::format("  {:<36} {:<34} {:>7} msgs", topic, st.type, st.count);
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
      BagSource src(paths, o);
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
