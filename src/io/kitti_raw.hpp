#pragma once
// KITTI raw drives as an input of `run` (SPEC §9): a `*_sync` drive directory
//   velodyne_points/{data/NNNNNNNNNN.bin, timestamps_start.txt, timestamps.txt, timestamps_end.txt}
//   oxts/{data/NNNNNNNNNN.txt, timestamps.txt}, image_02/{data/NNNNNNNNNN.png, timestamps.txt}
// with the date folder's calib_cam_to_cam.txt, calib_velo_to_cam.txt and calib_imu_to_velo.txt
// beside it (or inside it). Frame k is the k-th velodyne file; the body frame is the OXTS unit's
// (x forward, y left, z up), the world the body frame at the first OXTS sample, as the devkit's
// convertOxtsToPose makes it. The bins store no point time: it is reconstructed from the azimuth
// (KittiPointTimes), an approximation whose error docs/kitti.md bounds.
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "detect/file_detector.hpp"
#include "geometry/detection.hpp"
#include "io/frame_source.hpp"

namespace lidvel::io {

struct KittiOptions {
  std::string labels;   // a KITTI tracking label file (label_02/NNNN.txt); empty: DRIVE/label_02.txt when present
};

bool IsKittiDrive(const std::string& path);   // a directory holding velodyne_points/data
std::unique_ptr<FrameSource> OpenKittiRaw(const std::string& drive, const KittiOptions& options);

// "2011-09-26 13:02:25.964389445" (KITTI's local time, taken as UTC: only differences matter)
// → ns since the epoch; false when the text is not such a time.
bool ParseKittiTime(const std::string& text, int64_t* ns);

// One OXTS record's pose fields: latitude and longitude (deg), altitude (m), roll, pitch, yaw (rad).
struct OxtsRecord {
  double lat = 0, lon = 0, alt = 0, roll = 0, pitch = 0, yaw = 0;
  Vec3 v_body = Vec3::Zero();   // vf, vl, vu (m/s)
  Vec3 w_body = Vec3::Zero();   // wf, wl, wu (rad/s)
};
// The 30 whitespace-separated numbers of an oxts/data file; InputError naming `path` otherwise.
OxtsRecord ParseOxts(const std::string& text, const std::string& path);
// The devkit's convertOxtsToPose: Mercator (earth radius 6378137 m, scale cos(lat₀) of the first
// record), R = Rz(yaw) Ry(pitch) Rx(roll), every pose relative to the first.
std::vector<Iso3> OxtsToPoses(const std::vector<OxtsRecord>& records);

// A calib_*.txt file: "key: numbers" lines. Values(key, n) are exactly n numbers (InputError naming
// the file and key otherwise).
class KittiCalib {
 public:
  explicit KittiCalib(const std::string& path);
  std::vector<double> Values(const std::string& key, size_t n) const;
  Iso3 RigidRT(const std::string& key_r, const std::string& key_t) const;   // R (9) and T (3)
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::map<std::string, std::string> lines_;
};

// The per-point time of a rotating lidar from its azimuth: the turn runs from t_start to t_end,
// facing forward (the velodyne x axis) at t_fwd, clockwise seen from above when `clockwise`.
// Times are relative to t_start, in [0, t_end − t_start].
std::vector<double> KittiPointTimes(const std::vector<Vec3>& xyz, double t_start, double t_fwd, double t_end, bool clockwise);
// The spin direction from the file order (within a laser's ring the order is the firing order):
// the sign of the summed azimuth steps between consecutive points (steps under 2°).
// `steps` receives the number of steps counted and `agreeing` how many had the winning sign.
bool SpinsClockwise(const std::vector<Vec3>& xyz, long* steps = nullptr, long* agreeing = nullptr);

// KITTI tracking labels (frame, track id, type, truncated, occluded, alpha, 2D box l t r b,
// h w l, location x y z of the bottom centre in rectified camera-0 coordinates, rotation_y):
// 3D boxes as 8 corners in the lidar frame (T_velo_rect maps rectified camera 0 to velodyne)
// and the 2D boxes, by frame. DontCare rows are left out; a row that does not parse costs its
// frame (bad_frames), a row whose frame does not parse fails the file.
struct KittiLabels {
  std::map<int, std::vector<detect::CornerBox>> boxes;
  std::map<int, std::vector<detect::Box2D>> boxes_2d;
  std::map<int, std::string> bad_frames;
};
KittiLabels ParseKittiTrackingLabels(const std::string& text, const std::string& path, const Iso3& T_velo_rect);

}  // namespace lidvel::io
