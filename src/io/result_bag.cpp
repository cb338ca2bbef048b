// The second of the two files that include ROS headers (with io/bag_reader.cpp): the bags lidvel
// writes (result.bag, simulate --bag).
#include "io/result_bag.hpp"

#include <rosbag/bag.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <cstring>
#include <fmt/format.h>

#include "common/error.hpp"
#include "io/dataset.hpp"
#include "io/result_messages.hpp"

// livox_ros_driver/CustomMsg, serialized by hand (no Debian package): the bytes of one message,
// with the traits rosbag needs to record it — type, MD5 and the full definition, so that any reader
// (python3-rosbag, Foxglove) can decode it from the connection header alone.
namespace lidvel::io {
struct LivoxCustomMsgBytes {
  std::vector<uint8_t> bytes;
};
}  // namespace lidvel::io

namespace ros::message_traits {
template <>
struct MD5Sum<lidvel::io::LivoxCustomMsgBytes> {
  static const char* value() { return "e4d6829bdfe657cb6c21a746c86b21a6"; }
  static const char* value(const lidvel::io::LivoxCustomMsgBytes&) { return value(); }
};
template <>
struct DataType<lidvel::io::LivoxCustomMsgBytes> {
  static const char* value() { return "livox_ros_driver/CustomMsg"; }
  static const char* value(const lidvel::io::LivoxCustomMsgBytes&) { return value(); }
};
template <>
struct Definition<lidvel::io::LivoxCustomMsgBytes> {
  // src/io/livox_msg/*.msg and std_msgs/Header, concatenated as genmsg does.
  static const char* value() {
    return "Header header\nuint64 timebase\nuint32 point_num\nuint8 lidar_id\nuint8[3] rsvd\nCustomPoint[] points\n\n"
           "================================================================================\n"
           "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\n"
           "================================================================================\n"
           "MSG: livox_ros_driver/CustomPoint\nuint32 offset_time\nfloat32 x\nfloat32 y\nfloat32 z\nuint8 reflectivity\n"
           "uint8 tag\nuint8 line\n";
  }
  static const char* value(const lidvel::io::LivoxCustomMsgBytes&) { return value(); }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<lidvel::io::LivoxCustomMsgBytes> {
  template <typename Stream>
  inline static void write(Stream& stream, const lidvel::io::LivoxCustomMsgBytes& m) {
    std::memcpy(stream.advance(static_cast<uint32_t>(m.bytes.size())), m.bytes.data(), m.bytes.size());
  }
  template <typename Stream>
  inline static void read(Stream&, lidvel::io::LivoxCustomMsgBytes&) {}
  inline static uint32_t serializedLength(const lidvel::io::LivoxCustomMsgBytes& m) { return static_cast<uint32_t>(m.bytes.size()); }
};
}  // namespace ros::serialization

namespace lidvel::io {

namespace {

constexpr int64_t kNsPerS = 1000000000;

ros::Time RosTime(int64_t ns) { return ros::Time(static_cast<uint32_t>(ns / kNsPerS), static_cast<uint32_t>(ns % kNsPerS)); }

geometry_msgs::Quaternion Quat(const Eigen::Quaterniond& q) {
  geometry_msgs::Quaternion m;
  m.w = q.w();
  m.x = q.x();
  m.y = q.y();
  m.z = q.z();
  return m;
}

// Arrival delays after the end of what a message describes (a driver's and a network's latency).
constexpr int64_t kLidarDelay_ns = 13000000, kImageDelay_ns = 21000000, kPoseDelay_ns = 2000000;

template <class T>
void Put(std::vector<uint8_t>& b, T v) {
  const auto* p = reinterpret_cast<const uint8_t*>(&v);
  b.insert(b.end(), p, p + sizeof(T));
}

LivoxCustomMsgBytes LivoxMessage(uint32_t seq, int64_t t0_ns, const std::string& frame_id, const PointCloud& c) {
  LivoxCustomMsgBytes m;
  std::vector<uint8_t>& b = m.bytes;
  b.reserve(64 + 19 * c.size());
  Put<uint32_t>(b, seq);
  Put<uint32_t>(b, static_cast<uint32_t>(t0_ns / kNsPerS));
  Put<uint32_t>(b, static_cast<uint32_t>(t0_ns % kNsPerS));
  Put<uint32_t>(b, static_cast<uint32_t>(frame_id.size()));
  b.insert(b.end(), frame_id.begin(), frame_id.end());
  Put<uint64_t>(b, static_cast<uint64_t>(t0_ns));   // timebase: the first point's time, ns
  Put<uint32_t>(b, static_cast<uint32_t>(c.size()));
  Put<uint8_t>(b, 0);                                // lidar_id
  for (int k = 0; k < 3; ++k) Put<uint8_t>(b, 0);    // rsvd
  Put<uint32_t>(b, static_cast<uint32_t>(c.size()));
  for (size_t i = 0; i < c.size(); ++i) {
    Put<uint32_t>(b, static_cast<uint32_t>(std::llround(c.t[i] * 1e9)));
    for (int a = 0; a < 3; ++a) Put<float>(b, static_cast<float>(c.xyz[i][a]));
    Put<uint8_t>(b, static_cast<uint8_t>(std::clamp(std::lround(c.intensity[i]), 0L, 255L)));
    Put<uint8_t>(b, 0);   // tag: normal return
    Put<uint8_t>(b, c.line[i]);
  }
  return m;
}

geometry_msgs::TransformStamped Transform(const ros::Time& stamp, const std::string& parent, const std::string& child, const Iso3& T) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = stamp;
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform.translation.x = T.translation().x();
  m.transform.translation.y = T.translation().y();
  m.transform.translation.z = T.translation().z();
  m.transform.rotation = Quat(Eigen::Quaterniond(T.linear()).normalized());
  return m;
}

int64_t DatasetNs(double t_s) { return std::llround(t_s * 1e9); }

}  // namespace

void WriteDatasetBag(const Dataset& ds, const std::filesystem::path& bag_path, int64_t epoch_ns) {
  const std::filesystem::path tmp = bag_path.string() + ".partial";
  rosbag::Bag bag;
  try {
    bag.open(tmp.string(), rosbag::bagmode::Write);
    // (record time, kind, index), written in record order as a recorder would.
    enum Kind { kPose = 0, kImage = 1, kLidar = 2 };
    std::vector<std::tuple<int64_t, int, size_t>> events;
    for (size_t k = 0; k < ds.frames().size(); ++k) {
      const FrameRecord& f = ds.frames()[k];
      events.emplace_back(epoch_ns + DatasetNs(f.t1) + kLidarDelay_ns, kLidar, k);
      if (!f.image.empty() && ds.info().camera) events.emplace_back(epoch_ns + DatasetNs(f.t0) + kImageDelay_ns, kImage, k);
    }
    const auto& poses = ds.poses().samples();
    for (size_t i = 0; i < poses.size(); ++i) events.emplace_back(epoch_ns + DatasetNs(poses[i].t) + kPoseDelay_ns, kPose, i);
    std::sort(events.begin(), events.end());
    const ros::Time first = RosTime(std::get<0>(events.front()));
    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(Transform(first, "base_link", "livox_frame", ds.info().T_B_L));
    if (ds.info().camera) tf.transforms.push_back(Transform(first, "base_link", "camera_optical", ds.info().T_B_C));
    bag.write("/tf_static", first, tf);
    for (const auto& [record_ns, kind, i] : events) {
      const ros::Time at = RosTime(record_ns);
      if (kind == kPose) {
        nav_msgs::Odometry m;
        m.header.seq = static_cast<uint32_t>(i);
        m.header.stamp = RosTime(epoch_ns + DatasetNs(poses[i].t));
        m.header.frame_id = "map";
        m.child_frame_id = "base_link";
        m.pose.pose.position.x = poses[i].T.translation().x();
        m.pose.pose.position.y = poses[i].T.translation().y();
        m.pose.pose.position.z = poses[i].T.translation().z();
        m.pose.pose.orientation = Quat(Eigen::Quaterniond(poses[i].T.linear()).normalized());
        bag.write("/ins/odometry", at, m);
      } else if (kind == kLidar) {
        const PointCloud c = ds.LoadCloud(i);
        bag.write("/livox/lidar", at, LivoxMessage(static_cast<uint32_t>(i), epoch_ns + DatasetNs(ds.frames()[i].t0), "livox_frame", c));
      } else {
        const cv::Mat img = ds.LoadImage(i);
        const CameraIntrinsics& K = *ds.info().camera;
        sensor_msgs::Image m;
        m.header.seq = static_cast<uint32_t>(i);
        m.header.stamp = RosTime(epoch_ns + DatasetNs(ds.frames()[i].t0));
        m.header.frame_id = "camera_optical";
        m.height = static_cast<uint32_t>(img.rows);
        m.width = static_cast<uint32_t>(img.cols);
        m.encoding = "bgr8";
        m.step = static_cast<uint32_t>(img.cols * 3);
        const cv::Mat cont = img.isContinuous() ? img : img.clone();
        m.data.assign(cont.data, cont.data + static_cast<size_t>(m.step) * m.height);
        bag.write("/camera/image_raw", at, m);
        sensor_msgs::CameraInfo info;
        info.header = m.header;
        info.width = static_cast<uint32_t>(K.width);
        info.height = static_cast<uint32_t>(K.height);
        info.distortion_model = "plumb_bob";
        info.D.assign(5, 0.0);
        info.K = {K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1};
        info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        info.P = {K.fx, 0, K.cx, 0, 0, K.fy, K.cy, 0, 0, 0, 1, 0};
        bag.write("/camera/camera_info", at, info);
      }
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(bag_path.string() + ": cannot write the bag: " + e.what());
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  std::filesystem::rename(tmp, bag_path);
}

struct ResultBagWriter::Impl {
  std::filesystem::path path, tmp;
  int64_t origin_ns;
  std::string world, base;
  rosbag::Bag bag;
  bool open = false;
};

ResultBagWriter::ResultBagWriter(const std::filesystem::path& path, int64_t origin_ns, std::string world_frame, std::string base_frame)
    : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->tmp = path.string() + ".partial";
  impl_->origin_ns = origin_ns;
  impl_->world = std::move(world_frame);
  impl_->base = std::move(base_frame);
  try {
    impl_->bag.open(impl_->tmp.string(), rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw InputError(path.string(), "", "", std::string("cannot write the bag: ") + e.what());
  }
  impl_->open = true;
}

ResultBagWriter::~ResultBagWriter() {
  if (impl_->open) {
    try {
      impl_->bag.close();
    } catch (...) {
    }
    std::error_code ec;
    std::filesystem::remove(impl_->tmp, ec);
  }
}

namespace {

sensor_msgs::PointCloud2 ToRos(const std_msgs::Header& header, const OutCloud& c) {
  sensor_msgs::PointCloud2 m;
  m.header = header;
  m.height = 1;
  m.width = c.width;
  for (const PointFieldMsg& f : c.fields) {
    sensor_msgs::PointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = f.datatype;
    pf.count = f.count;
    m.fields.push_back(pf);
  }
  m.point_step = c.point_step;
  m.row_step = c.point_step * c.width;
  m.is_bigendian = false;
  m.is_dense = true;
  m.data = c.data;
  return m;
}

geometry_msgs::Point Point(const Vec3& p) {
  geometry_msgs::Point m;
  m.x = p.x(), m.y = p.y(), m.z = p.z();
  return m;
}

visualization_msgs::MarkerArray ToRos(const std_msgs::Header& header, const std::vector<OutMarker>& markers) {
  visualization_msgs::MarkerArray a;
  for (const OutMarker& o : markers) {
    visualization_msgs::Marker m;
    m.header = header;
    m.ns = o.ns;
    m.id = o.id;
    m.type = o.type;
    m.action = o.action;
    m.pose.position = Point(o.position);
    m.pose.orientation = Quat(o.orientation);
    m.scale.x = o.scale.x(), m.scale.y = o.scale.y(), m.scale.z = o.scale.z();
    m.color.r = o.rgba[0], m.color.g = o.rgba[1], m.color.b = o.rgba[2], m.color.a = o.rgba[3];
    for (const Vec3& p : o.points) m.points.push_back(Point(p));
    m.text = o.text;
    a.markers.push_back(m);
  }
  return a;
}

tf2_msgs::TFMessage TfMsg(const std_msgs::Header& header, const std::string& base, const Iso3& T_W_B) {
  tf2_msgs::TFMessage tf;
  tf.transforms.push_back(Transform(header.stamp, header.frame_id, base, T_W_B));
  return tf;
}

}  // namespace

void ResultBagWriter::Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B) {
  const ResultMessages m = BuildResultMessages(r, ego_world, T_W_B, impl_->origin_ns, impl_->world, impl_->base);
  const ros::Time stamp = RosTime(m.stamp_ns);
  std_msgs::Header header;
  header.seq = m.seq;
  header.stamp = stamp;
  header.frame_id = m.world;
  try {
    impl_->bag.write("/tf", stamp, TfMsg(header, m.base, m.T_W_B));
    impl_->bag.write("/lidvel/corrected", stamp, ToRos(header, m.corrected));
    impl_->bag.write("/lidvel/ego_undistorted", stamp, ToRos(header, m.ego));
    impl_->bag.write("/lidvel/markers", stamp, ToRos(header, m.markers));
    impl_->bag.write("/lidvel/tracks", stamp, ToRos(header, m.tracks));
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("{}: frame {}: cannot write the bag: {}", impl_->path.string(), r.frame, e.what()));
  }
}

void ResultBagWriter::Close() {
  impl_->bag.close();
  impl_->open = false;
  std::filesystem::rename(impl_->tmp, impl_->path);
}

}  // namespace lidvel::io
