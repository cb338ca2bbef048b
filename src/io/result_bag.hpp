#pragma once
// OUT/result.bag of a run on a ROS 1 bag (SPEC §9), for RViz and Foxglove: the topics of
// io/result_messages.hpp in ROS 1 serialization. Written under a temporary name and renamed by
// Close(): never half a bag.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/pipeline.hpp"

namespace lidvel::io {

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
