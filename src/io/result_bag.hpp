#pragma once
// OUT/result.bag of a run on a bag (SPEC §9), for RViz and Foxglove. Topics (docs/bags.md):
//   /lidvel/corrected       sensor_msgs/PointCloud2, frame map: x y z intensity t (float32, s since
//                           the frame start) track (int32, −1 static): the corrected cloud
//   /lidvel/ego_undistorted sensor_msgs/PointCloud2, frame map: x y z intensity t, ego motion only
//   /lidvel/markers         visualization_msgs/MarkerArray: DELETEALL, then per track a box, a
//                           velocity arrow (1 s of motion) and a text "id class speed"
//   /lidvel/tracks          sensor_msgs/PointCloud2, frame map, one point per track: the tracks.csv
//                           columns as float64 fields (see TrackFieldNames())
//   /tf                     tf2_msgs/TFMessage map → base_link at each frame's reference time
// Stamps are the frames' reference times (absolute, ns); the record time equals the stamp.
// Written under a temporary name and renamed by Close(): never half a bag.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/pipeline.hpp"

namespace lidvel::io {

// The per-track fields of /lidvel/tracks, in order; class_id: 0 car, 1 truck, 2 cyclist,
// 3 pedestrian, −1 other.
const std::vector<std::string>& TrackFieldNames();

class ResultBagWriter {
 public:
  ResultBagWriter(const std::filesystem::path& path, int64_t origin_ns, std::string world_frame = "map",
                  std::string base_frame = "base_link");
  ~ResultBagWriter();
  ResultBagWriter(const ResultBagWriter&) = delete;
  ResultBagWriter& operator=(const ResultBagWriter&) = delete;
  // r: the frame's result; ego_world: its cloud after ego undistortion only; T_W_B at r.t_ref.
  void Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidvel::io
