#pragma once
// The ROS messages lidvel reads, as plain structs, and one decoder each for both wire formats
// (io/wire.hpp): only the fields lidvel uses are kept, every field is read (and checked) in order.
// The type names are the ROS 1 spelling ("sensor_msgs/PointCloud2"); a ROS 2 type
// ("sensor_msgs/msg/PointCloud2") is mapped to it by RosTypeName().
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "io/wire.hpp"

namespace lidvel::io {

// "pkg/msg/Name" → "pkg/Name"; a ROS 1 name is returned unchanged.
std::string RosTypeName(const std::string& type);

struct PointFieldMsg {
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;   // sensor_msgs/PointField: 1 int8 … 7 float32, 8 float64
  uint32_t count = 0;
};
struct PointCloud2Msg {
  MsgHeader header;
  uint32_t height = 0, width = 0;
  std::vector<PointFieldMsg> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0, row_step = 0;
  std::vector<uint8_t> data;
};
// livox_ros_driver{,2}/CustomMsg.
struct LivoxPointMsg {
  uint32_t offset_time = 0;   // ns since timebase
  float x = 0, y = 0, z = 0;
  uint8_t reflectivity = 0, tag = 0, line = 0;
};
struct LivoxMsg {
  MsgHeader header;
  uint64_t timebase = 0;
  uint32_t point_num = 0;
  std::vector<LivoxPointMsg> points;
};
struct ImageMsg {
  MsgHeader header;
  uint32_t height = 0, width = 0;
  std::string encoding;
  uint32_t step = 0;
  std::vector<uint8_t> data;
};
struct CompressedImageMsg {
  MsgHeader header;
  std::string format;
  std::vector<uint8_t> data;
};
struct CameraInfoMsg {
  MsgHeader header;
  uint32_t height = 0, width = 0;
  std::string distortion_model;
  std::vector<double> D;
  std::array<double, 9> K{};
};
// nav_msgs/Odometry and geometry_msgs/PoseStamped: the pose; tf2_msgs/TFMessage: its transforms.
struct PoseMsg {
  MsgHeader header;
  std::string child_frame_id;       // Odometry, TransformStamped
  std::array<double, 3> position{};
  std::array<double, 4> orientation{};   // w x y z
};
struct ImuMsg {
  MsgHeader header;
  std::array<double, 3> angular_velocity{}, linear_acceleration{};
};

// Each reads one whole message; throws MessageError naming the field.
PointCloud2Msg ReadPointCloud2(WireReader& r);
LivoxMsg ReadLivox(WireReader& r);
ImageMsg ReadImage(WireReader& r);
CompressedImageMsg ReadCompressedImage(WireReader& r);
CameraInfoMsg ReadCameraInfo(WireReader& r);
PoseMsg ReadOdometry(WireReader& r);
PoseMsg ReadPoseStamped(WireReader& r);
std::vector<PoseMsg> ReadTfMessage(WireReader& r);
ImuMsg ReadImu(WireReader& r);

}  // namespace lidvel::io
