#pragma once
// What `run` reads, whatever INPUT is (a dataset directory, one or more ROS 1 bags): the sensor
// rig, the pose stream and the frames, one at a time, as the core's own types. The pipeline never
// learns where a frame came from.
//
// Times: the core works in seconds as doubles. An input with absolute epoch stamps (a bag) gives
// them relative to its time origin, an integer number of nanoseconds (≈1.7e18 ns), so that no
// absolute time passes through a double: at 1.7e9 s a double resolves only 2.4e-7 s.
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "detect/file_detector.hpp"
#include "geometry/detection.hpp"
#include "geometry/point_cloud.hpp"
#include "geometry/pose_stream.hpp"
#include "odometry/imu.hpp"
#include "pipeline/pipeline.hpp"

namespace lidvel::io {

struct SourceFrame {
  int frame = 0;                 // k-th lidar scan in time order, from 0
  double t0 = 0, t1 = 0;         // s, relative to the source's time origin
  PointCloud cloud;              // lidar frame, t in s since t0; point i = i-th point of the message/file
  std::vector<uint32_t> index;   // when points were dropped on reading: each point's position in the message
  cv::Mat image;                 // BGR, undistorted; empty: no image for this frame
  double image_t = 0;            // the image's own stamp (same origin)
  std::string where;             // "FILE: frame k" / "BAG: topic T message i (frame k)" for messages
};

// Boxes an input carries for the `file` detector (KITTI tracking labels, the published layout's
// detection_3d/ and detection_2d/), by frame; a frame whose boxes did not parse is in bad_frames.
struct InputBoxes {
  std::map<int, std::vector<detect::CornerBox>> boxes;      // lidar frame
  std::map<int, std::vector<detect::Box2D>> boxes_2d;
  std::map<int, std::string> bad_frames;
};

// Point `i` of a message or file kept in `cloud` (points are kept in input order): once a point
// before it has been dropped, `index` holds every kept point's position in the input (SourceFrame).
inline void KeepPoint(PointCloud& cloud, std::vector<uint32_t>& index, uint32_t i, const Vec3& p, float intensity, double t,
                      uint8_t line) {
  if (index.empty() && cloud.size() != i) {   // the first kept point after a drop: map those before
    for (uint32_t j = 0; j < cloud.size(); ++j) index.push_back(j);
    index.push_back(i);
  } else if (!index.empty()) {
    index.push_back(i);
  }
  cloud.push_back(p, intensity, t, line);
}

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual size_t size() const = 0;
  virtual const pipeline::SensorRig& rig() const = 0;
  virtual const PoseStream& poses() const = 0;   // T_W_B(t), same time origin as the frames
  virtual double frame_rate_hz() const = 0;
  // The absolute time of relative time 0 in ns since the Unix epoch; 0 when the input's times are
  // already relative (a simulated dataset).
  virtual int64_t time_origin_ns() const = 0;
  // Frame k (0 ≤ k < size()), read now; throws InputError naming the file, message and field.
  // Frames are read in increasing k by `run`; a source may rely on that for streaming.
  virtual SourceFrame Load(size_t k, bool with_image) = 0;
  // The frame's nominal span without reading it (for error messages and skipped-frame lists).
  virtual std::pair<double, double> Span(size_t k) const = 0;
  // What run.json records about the input (paths, topics, counters).
  virtual nlohmann::ordered_json Describe() const = 0;
  // The input's own boxes for the file detector; nullptr when it has none.
  virtual const InputBoxes* boxes() const { return nullptr; }
  // The IMU's samples in the body frame, in time order (gyro rad/s, accel m/s²); nullptr: none.
  virtual const std::vector<odometry::ImuSample>* imu() const { return nullptr; }
};

// Recording inputs (ROS 1 bags, ROS 2 recordings; io/recording_source.cpp): which topics and frames to take.
struct BagOptions {
  std::string lidar_topic, image_topic, camera_info_topic, pose_topic, imu_topic;   // empty: by type
  std::string world_frame = "map";       // /tf poses: world_frame → base_frame
  std::string base_frame = "base_link";  // extrinsics: base_frame → the sensors' header frame ids
  std::string calib;                     // YAML (T_B_L, T_B_C, camera, D) supplying or overriding the bag's
  // An image belongs to the frame whose start is nearest its stamp, within this fraction of the period.
  double image_match_fraction = 0.5;
  // Livox CustomMsg: drop points whose tag has any of these bits set (0: keep all). Bits 0–1 the
  // spatial-position noise confidence, 2–3 the intensity noise confidence, 4–5 the return number
  // (docs/bags.md); 0x0f drops every point the lidar flags as possible noise.
  unsigned livox_tag_mask = 0;
};

// A recording `run` reads as a stream: .bag files (ROS 1), or a rosbag2 directory, .mcap or .db3
// file (ROS 2, io/recording.hpp).
bool IsBagPath(const std::string& path);
bool IsRos1BagPath(const std::string& path);
// One stream of one or more bags of one split recording (any order), or of one ROS 2 recording.
// Reads the poses, extrinsics and camera info up front and indexes the lidar and image messages
// by header stamp.
std::unique_ptr<FrameSource> OpenBags(const std::vector<std::string>& bags, const BagOptions& options);
// `lidvel info`: topics, types, counts, rates, span, and what `run` would take and why.
std::string BagInfo(const std::vector<std::string>& bags, const BagOptions& options);

// Absolute time of a relative time, with nanosecond digits: "1700000000.123456789".
std::string AbsoluteTimeText(int64_t origin_ns, double t_rel_s);

}  // namespace lidvel::io
