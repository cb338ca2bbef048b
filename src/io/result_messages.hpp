#pragma once
// What a run writes per frame into its result recording (OUT/result.bag, OUT/result.mcap), built
// once and serialized by each writer (io/result_bag.cpp: ROS 1; io/result_mcap.cpp: ROS 2 CDR).
// Topics (docs/bags.md):
//   /lidvel/corrected       sensor_msgs/PointCloud2, frame map: x y z intensity t (float32, s since
//                           the frame start) track (int32, −1 static): the corrected cloud
//   /lidvel/ego_undistorted sensor_msgs/PointCloud2, frame map: x y z intensity t, ego motion only
//   /lidvel/markers         visualization_msgs/MarkerArray: DELETEALL, then per track a box, a
//                           velocity arrow (1 s of motion) and a text "id class speed"
//   /lidvel/tracks          sensor_msgs/PointCloud2, frame map, one point per track: the tracks.csv
//                           columns as float64 fields (see TrackFieldNames())
//   /tf                     tf2_msgs/TFMessage map → base_link at each frame's reference time
// Stamps are the frames' reference times (absolute ns); the record time equals the stamp.
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "io/ros_messages.hpp"
#include "pipeline/pipeline.hpp"

namespace lidvel::io {

// The per-track fields of /lidvel/tracks, in order; class_id: 0 car, 1 truck, 2 cyclist,
// 3 pedestrian, −1 other.
const std::vector<std::string>& TrackFieldNames();

// A PointCloud2 body (height 1, little-endian, dense).
struct OutCloud {
  std::vector<PointFieldMsg> fields;
  uint32_t point_step = 0, width = 0;
  std::vector<uint8_t> data;
};
// A visualization_msgs/Marker: the fields lidvel sets (the rest zero).
struct OutMarker {
  enum Type : int32_t { kArrow = 0, kCube = 1, kText = 9 };
  enum Action : int32_t { kAdd = 0, kDeleteAll = 3 };
  std::string ns;
  int32_t id = 0, type = kCube, action = kAdd;
  Vec3 position = Vec3::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Vec3 scale = Vec3::Zero();
  std::array<float, 4> rgba{0, 0, 0, 0};
  std::vector<Vec3> points;
  std::string text;
};
struct ResultMessages {
  int64_t stamp_ns = 0;
  uint32_t seq = 0;   // the frame (ROS 1 header.seq)
  std::string world, base;
  Iso3 T_W_B = Iso3::Identity();
  OutCloud corrected, ego, tracks;
  std::vector<OutMarker> markers;
};

// r: the frame's result; ego_world: its cloud after ego undistortion only; T_W_B at r.t_ref.
ResultMessages BuildResultMessages(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B, int64_t origin_ns,
                                   const std::string& world, const std::string& base);

}  // namespace lidvel::io
