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

class Dataset;
// `lidvel simulate --bag`: a dataset directory written as a car records it (docs/bags.md):
// livox_ros_driver/CustomMsg on /livox/lidar, sensor_msgs/Image bgr8 on /camera/image_raw with
// CameraInfo beside it, nav_msgs/Odometry map → base_link on /ins/odometry, /tf_static base_link →
// livox_frame and camera_optical. Stamps are the dataset's times plus epoch_ns; each message is
// recorded at its arrival (the lidar frame after its scan, the image after its exposure).
void WriteDatasetBag(const Dataset& dataset, const std::filesystem::path& bag_path, int64_t epoch_ns);
constexpr int64_t kSimulatedBagEpoch_ns = 1700000000LL * 1000000000LL;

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
