// OUT/result.mcap (io/result_mcap.hpp): io/result_messages.hpp's topics as ROS 2 CDR in MCAP.
#include "io/result_mcap.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "io/mcap.hpp"
#include "io/result_messages.hpp"
#include "io/wire.hpp"

namespace lidvel::io {

namespace {

// The ROS 2 Humble definitions of the written types and their dependencies (constants left out:
// they change no byte of a message).
const std::map<std::string, std::string>& Definitions() {
  static const std::map<std::string, std::string> d = {
      {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
      {"builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"},
      {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"},
      {"geometry_msgs/Transform", "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"},
      {"geometry_msgs/TransformStamped", "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"},
      {"tf2_msgs/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
      {"sensor_msgs/PointField", "string name\nuint32 offset\nuint8 datatype\nuint32 count\n"},
      {"sensor_msgs/PointCloud2",
       "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\n"
       "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"},
      {"visualization_msgs/Marker",
       "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n"
       "geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\n"
       "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring text\nstring mesh_resource\n"
       "bool mesh_use_embedded_materials\n"},
      {"visualization_msgs/MarkerArray", "visualization_msgs/Marker[] markers\n"},
  };
  return d;
}

// The dependencies of a definition, depth first, each once.
void Dependencies(const std::string& type, std::vector<std::string>& out) {
  std::istringstream in(Definitions().at(type));
  std::string line;
  while (std::getline(in, line)) {
    std::string t = line.substr(0, line.find(' '));
    t = t.substr(0, t.find('['));
    if (t.find('/') == std::string::npos || std::find(out.begin(), out.end(), t) != out.end()) continue;
    out.push_back(t);
    Dependencies(t, out);
  }
}

void Vector(CdrWriter& w, const Vec3& v) {
  for (int a = 0; a < 3; ++a) w.Put<double>(v[a]);
}
void Quaternion(CdrWriter& w, const Eigen::Quaterniond& q) {
  w.Put<double>(q.x());
  w.Put<double>(q.y());
  w.Put<double>(q.z());
  w.Put<double>(q.w());
}

std::vector<uint8_t> PointCloud2Cdr(const ResultMessages& m, const OutCloud& c) {
  CdrWriter w;
  w.Header(m.stamp_ns, m.world);
  w.Put<uint32_t>(1);
  w.Put<uint32_t>(c.width);
  w.Put<uint32_t>(static_cast<uint32_t>(c.fields.size()));
  for (const PointFieldMsg& f : c.fields) {
    w.String(f.name);
    w.Put<uint32_t>(f.offset);
    w.Put<uint8_t>(f.datatype);
    w.Put<uint32_t>(f.count);
  }
  w.Bool(false);
  w.Put<uint32_t>(c.point_step);
  w.Put<uint32_t>(c.point_step * c.width);
  w.Blob(c.data.data(), c.data.size());
  w.Bool(true);
  return std::move(w.bytes());
}

std::vector<uint8_t> MarkerArrayCdr(const ResultMessages& m) {
  CdrWriter w;
  w.Put<uint32_t>(static_cast<uint32_t>(m.markers.size()));
  for (const OutMarker& o : m.markers) {
    w.Header(m.stamp_ns, m.world);
    w.String(o.ns);
    w.Put<int32_t>(o.id);
    w.Put<int32_t>(o.type);
    w.Put<int32_t>(o.action);
    Vector(w, o.position);
    Quaternion(w, o.orientation);
    Vector(w, o.scale);
    for (float c : o.rgba) w.Put<float>(c);
    w.Time(0);          // lifetime: forever (the next frame's DELETEALL clears it)
    w.Bool(false);      // frame_locked
    w.Put<uint32_t>(static_cast<uint32_t>(o.points.size()));
    for (const Vec3& p : o.points) Vector(w, p);
    w.Put<uint32_t>(0);   // colors
    w.String(o.text);
    w.String("");         // mesh_resource
    w.Bool(false);
  }
  return std::move(w.bytes());
}

std::vector<uint8_t> TfCdr(const ResultMessages& m) {
  CdrWriter w;
  w.Put<uint32_t>(1);
  w.Header(m.stamp_ns, m.world);
  w.String(m.base);
  Vector(w, m.T_W_B.translation());
  Quaternion(w, Eigen::Quaterniond(m.T_W_B.linear()).normalized());
  return std::move(w.bytes());
}

}  // namespace

std::string Ros2SchemaText(const std::string& type) {
  const std::string t = RosTypeName(type);
  std::string s = Definitions().at(t);
  std::vector<std::string> deps;
  Dependencies(t, deps);
  for (const std::string& d : deps) s += std::string(80, '=') + "\nMSG: " + d + "\n" + Definitions().at(d);
  return s;
}

struct ResultMcapWriter::Impl {
  std::filesystem::path path, tmp;
  int64_t origin_ns = 0;
  std::string world, base;
  std::unique_ptr<mcap::Writer> writer;
  uint16_t tf = 0, corrected = 0, ego = 0, markers = 0, tracks = 0;
};

ResultMcapWriter::ResultMcapWriter(const std::filesystem::path& path, int64_t origin_ns, std::string world_frame, std::string base_frame)
    : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = path;
  w.tmp = path.string() + ".partial";
  w.origin_ns = origin_ns;
  w.world = std::move(world_frame);
  w.base = std::move(base_frame);
  try {
    w.writer = std::make_unique<mcap::Writer>(w.tmp.string(), "ros2", "zstd");
  } catch (const std::exception& e) {
    throw InputError(path.string(), "", "", std::string("cannot write the MCAP file: ") + e.what());
  }
  auto channel = [&](const std::string& topic, const std::string& type, std::map<std::string, uint16_t>& schemas) {
    if (!schemas.count(type)) schemas[type] = w.writer->AddSchema(type, "ros2msg", Ros2SchemaText(type));
    return w.writer->AddChannel(schemas[type], topic, "cdr");
  };
  std::map<std::string, uint16_t> schemas;
  w.tf = channel("/tf", "tf2_msgs/msg/TFMessage", schemas);
  w.corrected = channel("/lidvel/corrected", "sensor_msgs/msg/PointCloud2", schemas);
  w.ego = channel("/lidvel/ego_undistorted", "sensor_msgs/msg/PointCloud2", schemas);
  w.markers = channel("/lidvel/markers", "visualization_msgs/msg/MarkerArray", schemas);
  w.tracks = channel("/lidvel/tracks", "sensor_msgs/msg/PointCloud2", schemas);
}

ResultMcapWriter::~ResultMcapWriter() {
  if (impl_->writer) {
    impl_->writer.reset();
    std::error_code ec;
    std::filesystem::remove(impl_->tmp, ec);
  }
}

void ResultMcapWriter::Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B) {
  Impl& w = *impl_;
  const ResultMessages m = BuildResultMessages(r, ego_world, T_W_B, w.origin_ns, w.world, w.base);
  const auto t = static_cast<uint64_t>(m.stamp_ns);
  w.writer->Write(w.tf, t, t, TfCdr(m));
  w.writer->Write(w.corrected, t, t, PointCloud2Cdr(m, m.corrected));
  w.writer->Write(w.ego, t, t, PointCloud2Cdr(m, m.ego));
  w.writer->Write(w.markers, t, t, MarkerArrayCdr(m));
  w.writer->Write(w.tracks, t, t, PointCloud2Cdr(m, m.tracks));
}

void ResultMcapWriter::Close() {
  impl_->writer->Close();
  impl_->writer.reset();
  std::filesystem::rename(impl_->tmp, impl_->path);
}

}  // namespace lidvel::io
