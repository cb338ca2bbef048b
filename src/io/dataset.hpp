#pragma once
// The native dataset directory (SPEC §6): dataset.yaml, frames.csv, lidar/*.pcd, camera/*.png,
// poses.csv and, for simulated data, gt/. The reader validates strictly and names the file,
// line or frame, and field of every problem; frames load lazily, one at a time.
#include <filesystem>
#include <optional>
#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "geometry/object_state.hpp"
#include "geometry/point_cloud.hpp"
#include "geometry/pose_stream.hpp"
#include "io/files.hpp"
#include "odometry/imu.hpp"

namespace lidvel::io {

struct DatasetInfo {
  int format_version = 1;
  std::string name;
  std::string lidar_model;
  double frame_rate_hz = 10;
  Iso3 T_B_L = Iso3::Identity();
  Iso3 T_B_C = Iso3::Identity();
  std::optional<CameraIntrinsics> camera;
};

struct FrameRecord {
  int frame = 0;
  double t0 = 0, t1 = 0;
  std::string lidar;   // relative to the dataset directory
  std::string image;   // empty: no image for this frame
};

class Dataset {
 public:
  static Dataset Open(const fs::path& dir);

  const fs::path& dir() const { return dir_; }
  const DatasetInfo& info() const { return info_; }
  const std::vector<FrameRecord>& frames() const { return frames_; }
  const PoseStream& poses() const { return poses_; }   // empty when the dataset has no poses.csv
  const std::vector<odometry::ImuSample>& imu() const { return imu_; }   // empty without imu.csv

  // Validated frame: finite coordinates, times inside [0, t1 − t0) and non-decreasing.
  PointCloud LoadCloud(size_t i) const;
  cv::Mat LoadImage(size_t i) const;                 // empty when the frame has no image
  std::vector<int32_t> LoadLabels(size_t i) const;   // empty when there is no ground truth

  bool has_ground_truth() const { return !gt_objects_.empty() || !gt_ego_.empty(); }
  const std::vector<ObjectState>& gt_objects() const { return gt_objects_; }
  const PoseStream& gt_ego() const { return gt_ego_; }

 private:
  fs::path dir_;
  DatasetInfo info_;
  std::vector<FrameRecord> frames_;
  PoseStream poses_, gt_ego_;
  std::vector<ObjectState> gt_objects_;
  std::vector<odometry::ImuSample> imu_;
};

class DatasetWriter {
 public:
  DatasetWriter(const fs::path& dir, bool overwrite);
  void WriteInfo(const DatasetInfo& info);
  void WriteFrame(int frame, double t0, double t1, const PointCloud& cloud_lidar,
                  const std::vector<int32_t>* labels, const cv::Mat* image);
  void WritePoses(const std::vector<StampedPose>& poses);
  void WriteImu(const std::vector<odometry::ImuSample>& imu);
  void WriteGroundTruth(const std::vector<StampedPose>& ego, const std::vector<ObjectState>& objects);
  void Commit();   // frames.csv, then the directory moves in place
  const fs::path& staging() const { return staged_.staging(); }

 private:
  StagedDirectory staged_;
  std::vector<FrameRecord> frames_;
};

std::string PosesCsv(const std::vector<StampedPose>& poses);
std::vector<StampedPose> ReadPosesCsv(const std::string& path);
// imu.csv (t,wx,wy,wz,ax,ay,az; rad/s, m/s², body frame): times strictly increasing, every value
// finite, rates and forces within what a vehicle IMU can report (a gross unit error is caught).
std::string ImuCsv(const std::vector<odometry::ImuSample>& imu);
std::vector<odometry::ImuSample> ReadImuCsv(const std::string& path);
std::vector<ObjectState> ReadObjectsCsv(const std::string& path);
class CsvReader;
// The box columns x y z yaw l w h of the current row (gt/objects.csv, tracks.csv).
Box3 ReadBoxColumns(const CsvReader& csv);
std::string FrameName(int frame);   // 000042

// An image file, its size checked against `camera` (when given) from the PNG header before it is
// decoded; InputError naming the path, `where` and the field (image, image_size) otherwise.
cv::Mat ReadImageFile(const std::string& path, const std::string& where, const CameraIntrinsics* camera);
// dataset.yaml's content (SPEC §6), every value checked; InputError naming `path` and the key.
DatasetInfo ReadDatasetInfo(const YAML::Node& root, const std::string& path);
// The largest frame number frames.csv may hold: frame numbers are ints throughout.
inline constexpr long kMaxFrameNumber = 2147483647;

}  // namespace lidvel::io
