// The second of the two files that include ROS headers (with io/bag_reader.cpp).
#include "io/result_bag.hpp"

#include <rosbag/bag.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <cstring>
#include <fmt/format.h>

#include "common/error.hpp"

namespace lidvel::io {

namespace {

constexpr int64_t kNsPerS = 1000000000;
// The velocity arrow shows one second of motion.
constexpr double kArrowSeconds = 1.0;

ros::Time RosTime(int64_t ns) { return ros::Time(static_cast<uint32_t>(ns / kNsPerS), static_cast<uint32_t>(ns % kNsPerS)); }

int ClassId(const std::string& cls) {
  if (cls == "car") return 0;
  if (cls == "truck") return 1;
  if (cls == "cyclist") return 2;
  if (cls == "pedestrian") return 3;
  return -1;
}

// A PointCloud2 of packed little-endian fields, filled column by column.
class CloudBuilder {
 public:
  CloudBuilder(const std_msgs::Header& header, size_t n, const std::vector<std::pair<std::string, uint8_t>>& fields) : n_(n) {
    msg_.header = header;
    msg_.height = 1;
    msg_.width = static_cast<uint32_t>(n);
    uint32_t offset = 0;
    for (const auto& [name, type] : fields) {
      sensor_msgs::PointField f;
      f.name = name;
      f.offset = offset;
      f.datatype = type;
      f.count = 1;
      msg_.fields.push_back(f);
      offset += type == sensor_msgs::PointField::FLOAT64 ? 8 : 4;
    }
    msg_.point_step = offset;
    msg_.row_step = offset * msg_.width;
    msg_.is_bigendian = false;
    msg_.is_dense = true;
    msg_.data.assign(static_cast<size_t>(msg_.row_step), 0);
  }
  template <class T>
  void Set(size_t field, size_t i, T v) {
    std::memcpy(msg_.data.data() + i * msg_.point_step + msg_.fields[field].offset, &v, sizeof(T));
  }
  const sensor_msgs::PointCloud2& msg() const { return msg_; }

 private:
  size_t n_;
  sensor_msgs::PointCloud2 msg_;
};

geometry_msgs::Quaternion Quat(const Eigen::Quaterniond& q) {
  geometry_msgs::Quaternion m;
  m.w = q.w();
  m.x = q.x();
  m.y = q.y();
  m.z = q.z();
  return m;
}

}  // namespace

const std::vector<std::string>& TrackFieldNames() {
  static const std::vector<std::string> names = {"track_id", "class_id", "x", "y", "z", "yaw", "l", "w", "h", "vx", "vy", "vz",
                                                 "cxx", "cxy", "cxz", "cyy", "cyz", "czz", "corrected"};
  return names;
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

void ResultBagWriter::Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B) {
  const int64_t stamp_ns = impl_->origin_ns + std::llround(r.t_ref * 1e9);
  const ros::Time stamp = RosTime(stamp_ns);
  std_msgs::Header header;
  header.seq = static_cast<uint32_t>(r.frame);
  header.stamp = stamp;
  header.frame_id = impl_->world;
  using PF = sensor_msgs::PointField;

  const PointCloud& c = r.corrected_world;
  CloudBuilder corrected(header, c.size(), {{"x", PF::FLOAT32}, {"y", PF::FLOAT32}, {"z", PF::FLOAT32}, {"intensity", PF::FLOAT32},
                                            {"t", PF::FLOAT32}, {"track", PF::INT32}});
  for (size_t i = 0; i < c.size(); ++i) {
    for (int a = 0; a < 3; ++a) corrected.Set(a, i, static_cast<float>(c.xyz[i][a]));
    corrected.Set(3, i, c.intensity[i]);
    corrected.Set(4, i, static_cast<float>(c.t[i]));
    corrected.Set(5, i, static_cast<int32_t>(r.point_track[i]));
  }
  CloudBuilder ego(header, ego_world.size(),
                   {{"x", PF::FLOAT32}, {"y", PF::FLOAT32}, {"z", PF::FLOAT32}, {"intensity", PF::FLOAT32}, {"t", PF::FLOAT32}});
  for (size_t i = 0; i < ego_world.size(); ++i) {
    for (int a = 0; a < 3; ++a) ego.Set(a, i, static_cast<float>(ego_world.xyz[i][a]));
    ego.Set(3, i, ego_world.intensity[i]);
    ego.Set(4, i, static_cast<float>(ego_world.t[i]));
  }

  std::vector<std::pair<std::string, uint8_t>> track_fields;
  for (const std::string& n : TrackFieldNames()) track_fields.emplace_back(n, PF::FLOAT64);
  CloudBuilder tracks(header, r.tracks.size(), track_fields);
  visualization_msgs::MarkerArray markers;
  visualization_msgs::Marker clear;
  clear.header = header;
  clear.ns = "lidvel";
  clear.action = visualization_msgs::Marker::DELETEALL;
  markers.markers.push_back(clear);
  for (size_t k = 0; k < r.tracks.size(); ++k) {
    const pipeline::TrackReport& t = r.tracks[k];
    const Vec3& p = t.box.bottom_center;
    const Mat3& C = t.velocity_covariance;
    const double values[] = {static_cast<double>(t.track_id), static_cast<double>(ClassId(t.cls)), p.x(), p.y(), p.z(), t.box.yaw,
                             t.box.l, t.box.w, t.box.h, t.velocity.x(), t.velocity.y(), t.velocity.z(), C(0, 0), C(0, 1), C(0, 2),
                             C(1, 1), C(1, 2), C(2, 2), t.corrected ? 1.0 : 0.0};
    for (size_t f = 0; f < track_fields.size(); ++f) tracks.Set(f, k, values[f]);

    visualization_msgs::Marker box;
    box.header = header;
    box.ns = "lidvel";
    box.id = 3 * t.track_id;
    box.type = visualization_msgs::Marker::CUBE;
    box.action = visualization_msgs::Marker::ADD;
    const Vec3 centre = t.box.center();
    box.pose.position.x = centre.x();
    box.pose.position.y = centre.y();
    box.pose.position.z = centre.z();
    box.pose.orientation = Quat(Eigen::Quaterniond(Eigen::AngleAxisd(t.box.yaw, Vec3::UnitZ())));
    box.scale.x = std::max(t.box.l, 0.01);
    box.scale.y = std::max(t.box.w, 0.01);
    box.scale.z = std::max(t.box.h, 0.01);
    box.color.r = t.corrected ? 1.0f : 0.3f;
    box.color.g = t.corrected ? 0.4f : 0.8f;
    box.color.b = 0.2f;
    box.color.a = 0.4f;
    markers.markers.push_back(box);

    visualization_msgs::Marker arrow = box;
    arrow.id = 3 * t.track_id + 1;
    arrow.type = visualization_msgs::Marker::ARROW;
    arrow.pose = geometry_msgs::Pose();
    arrow.pose.orientation.w = 1;
    geometry_msgs::Point a, b;
    a.x = centre.x(), a.y = centre.y(), a.z = centre.z();
    b.x = a.x + kArrowSeconds * t.velocity.x(), b.y = a.y + kArrowSeconds * t.velocity.y(), b.z = a.z + kArrowSeconds * t.velocity.z();
    arrow.points = {a, b};
    arrow.scale.x = 0.15;   // shaft diameter
    arrow.scale.y = 0.3;    // head diameter
    arrow.scale.z = 0.3;    // head length
    arrow.color.a = 1.0f;
    markers.markers.push_back(arrow);

    visualization_msgs::Marker text = box;
    text.id = 3 * t.track_id + 2;
    text.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    text.pose.position.z = p.z() + t.box.h + 0.5;
    text.scale.x = text.scale.y = 0;
    text.scale.z = 0.8;   // text height, m
    text.color.r = text.color.g = text.color.b = text.color.a = 1.0f;
    text.text = fmt::format("{} {} {:.1f} m/s", t.track_id, t.cls, t.velocity.norm());
    markers.markers.push_back(text);
  }

  tf2_msgs::TFMessage tf;
  geometry_msgs::TransformStamped T;
  T.header = header;
  T.child_frame_id = impl_->base;
  T.transform.translation.x = T_W_B.translation().x();
  T.transform.translation.y = T_W_B.translation().y();
  T.transform.translation.z = T_W_B.translation().z();
  T.transform.rotation = Quat(Eigen::Quaterniond(T_W_B.linear()).normalized());
  tf.transforms.push_back(T);

  try {
    impl_->bag.write("/tf", stamp, tf);
    impl_->bag.write("/lidvel/corrected", stamp, corrected.msg());
    impl_->bag.write("/lidvel/ego_undistorted", stamp, ego.msg());
    impl_->bag.write("/lidvel/markers", stamp, markers);
    impl_->bag.write("/lidvel/tracks", stamp, tracks.msg());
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
