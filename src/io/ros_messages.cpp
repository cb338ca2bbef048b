// One decoder per message for ROS 1 and ROS 2 alike (io/ros_messages.hpp). The field order is
// each message's definition (sensor_msgs, geometry_msgs, nav_msgs, tf2_msgs; livox_ros_driver's
// CustomMsg in src/io/livox_msg/), the same in both.
#include "io/ros_messages.hpp"

#include <cmath>

namespace lidvel::io {

namespace {

// A message that leaves bytes unread is not the definition lidvel reads (CDR may pad at most 7).
void Finish(const WireReader& r, const char* type) {
  if (r.left() > 7)
    throw MessageError{"", fmt::format("{} bytes left after the last field of {}: the message does not match its definition", r.left(), type)};
}
void Doubles(WireReader& r, double* out, size_t n, const char* field) {
  for (size_t i = 0; i < n; ++i) out[i] = r.Get<double>(field);
}
void SkipDoubles(WireReader& r, size_t n, const char* field) {
  for (size_t i = 0; i < n; ++i) r.Get<double>(field);
}
// geometry_msgs/Point (or Vector3), then Quaternion (x y z w) into w x y z.
void Pose(WireReader& r, PoseMsg& m, const char* position, const char* orientation) {
  Doubles(r, m.position.data(), 3, position);
  double xyzw[4];
  Doubles(r, xyzw, 4, orientation);
  m.orientation = {xyzw[3], xyzw[0], xyzw[1], xyzw[2]};
}

}  // namespace

std::string RosTypeName(const std::string& type) {
  const size_t a = type.find("/msg/");
  return a == std::string::npos ? type : type.substr(0, a) + "/" + type.substr(a + 5);
}

PointCloud2Msg ReadPointCloud2(WireReader& r) {
  PointCloud2Msg m;
  m.header = r.Header();
  m.height = r.Get<uint32_t>("height");
  m.width = r.Get<uint32_t>("width");
  const uint32_t nf = r.Count("fields", 13);
  for (uint32_t i = 0; i < nf; ++i) {
    PointFieldMsg f;
    f.name = r.String("fields.name");
    f.offset = r.Get<uint32_t>("fields.offset");
    f.datatype = r.Get<uint8_t>("fields.datatype");
    f.count = r.Get<uint32_t>("fields.count");
    m.fields.push_back(f);
  }
  m.is_bigendian = r.Bool("is_bigendian");
  m.point_step = r.Get<uint32_t>("point_step");
  m.row_step = r.Get<uint32_t>("row_step");
  m.data = r.Blob("data");
  r.Bool("is_dense");
  Finish(r, "sensor_msgs/PointCloud2");
  return m;
}

LivoxMsg ReadLivox(WireReader& r) {
  LivoxMsg m;
  m.header = r.Header();
  m.timebase = r.Get<uint64_t>("timebase");
  m.point_num = r.Get<uint32_t>("point_num");
  r.Get<uint8_t>("lidar_id");
  r.Take(3, "rsvd");
  const uint32_t n = r.Count("points", 19);
  if (n != m.point_num) throw MessageError{"point_num", fmt::format("point_num {} but {} points in the message", m.point_num, n)};
  m.points.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    LivoxPointMsg& p = m.points[i];
    p.offset_time = r.Get<uint32_t>("points.offset_time");
    p.x = r.Get<float>("points.x");
    p.y = r.Get<float>("points.y");
    p.z = r.Get<float>("points.z");
    p.reflectivity = r.Get<uint8_t>("points.reflectivity");
    p.tag = r.Get<uint8_t>("points.tag");
    p.line = r.Get<uint8_t>("points.line");
  }
  Finish(r, "livox_ros_driver/CustomMsg");
  return m;
}

ImageMsg ReadImage(WireReader& r) {
  ImageMsg m;
  m.header = r.Header();
  m.height = r.Get<uint32_t>("height");
  m.width = r.Get<uint32_t>("width");
  m.encoding = r.String("encoding");
  r.Get<uint8_t>("is_bigendian");
  m.step = r.Get<uint32_t>("step");
  m.data = r.Blob("data");
  Finish(r, "sensor_msgs/Image");
  return m;
}

CompressedImageMsg ReadCompressedImage(WireReader& r) {
  CompressedImageMsg m;
  m.header = r.Header();
  m.format = r.String("format");
  m.data = r.Blob("data");
  Finish(r, "sensor_msgs/CompressedImage");
  return m;
}

CameraInfoMsg ReadCameraInfo(WireReader& r) {
  CameraInfoMsg m;
  m.header = r.Header();
  m.height = r.Get<uint32_t>("height");
  m.width = r.Get<uint32_t>("width");
  m.distortion_model = r.String("distortion_model");
  m.D.resize(r.Count("D", 8));
  Doubles(r, m.D.data(), m.D.size(), "D");
  Doubles(r, m.K.data(), 9, "K");
  SkipDoubles(r, 9 + 12, "R");
  for (const char* f : {"binning_x", "binning_y", "roi.x_offset", "roi.y_offset", "roi.height", "roi.width"}) r.Get<uint32_t>(f);
  r.Bool("roi.do_rectify");
  Finish(r, "sensor_msgs/CameraInfo");
  return m;
}

PoseMsg ReadOdometry(WireReader& r) {
  PoseMsg m;
  m.header = r.Header();
  m.child_frame_id = r.String("child_frame_id");
  Pose(r, m, "pose.pose.position", "pose.pose.orientation");
  SkipDoubles(r, 36 + 6 + 36, "pose.covariance");
  Finish(r, "nav_msgs/Odometry");
  return m;
}

PoseMsg ReadPoseStamped(WireReader& r) {
  PoseMsg m;
  m.header = r.Header();
  Pose(r, m, "pose.position", "pose.orientation");
  Finish(r, "geometry_msgs/PoseStamped");
  return m;
}

std::vector<PoseMsg> ReadTfMessage(WireReader& r) {
  const uint32_t n = r.Count("transforms", 4 * 2 + 4 + 4 + 7 * 8);
  std::vector<PoseMsg> out(n);
  for (PoseMsg& m : out) {
    m.header = r.Header();
    m.child_frame_id = r.String("transforms.child_frame_id");
    Pose(r, m, "transforms.transform.translation", "transforms.transform.rotation");
  }
  Finish(r, "tf2_msgs/TFMessage");
  return out;
}

ImuMsg ReadImu(WireReader& r) {
  ImuMsg m;
  m.header = r.Header();
  SkipDoubles(r, 4 + 9, "orientation");
  Doubles(r, m.angular_velocity.data(), 3, "angular_velocity");
  SkipDoubles(r, 9, "angular_velocity_covariance");
  Doubles(r, m.linear_acceleration.data(), 3, "linear_acceleration");
  SkipDoubles(r, 9, "linear_acceleration_covariance");
  Finish(r, "sensor_msgs/Imu");
  return m;
}

}  // namespace lidvel::io
