#pragma once
// 2D detections joined to the lidar (SPEC §3.2). Each 3D box (from any 3D detector, or none) is
// moved to the image's time with the velocity of the track it lies on (the box describes
// mid-frame), projected into the image with K T_C_W and matched to the 2D boxes by IoU (Hungarian); a
// matched 2D box becomes the object's camera ROI. A 2D box left unmatched seeds a 3D box from
// its frustum: the non-ground returns that project into it, cut to the nearest dominant cluster
// of their depths, boxed like a lidar cluster. This is how `--detector onnx` (2D only) tracks.
#include <memory>
#include <map>

#include "detect/cluster.hpp"
#include "detect/detection2d.hpp"
#include "detect/detector.hpp"

namespace lidvel::detect {

struct CameraAidedOptions {
  double min_iou = 0.3;             // 2D–3D association gate on the projected box
  double frustum_margin_px = 4.0;   // growth of a 2D box before it cuts the frustum
  double depth_gap_m = 1.0;         // depth clusters are separated by gaps at least this wide
  double dominant_fraction = 0.5;   // the nearest cluster holding this share of the largest wins
  int min_points = 10;              // fewer returns in the chosen cluster: no 3D box
  double min_seed_iou = 0.15;       // a seeded box must project back onto its 2D box this well
  double min_score = 0.3;           // 2D boxes below this score are ignored
};

// The returns (indices into points_world) of one 2D box's frustum, cut by their depth
// distribution; empty when nothing qualifies. `height` gives each point's height above ground.
std::vector<int> FrustumPoints(const PointCloud& points_world, const std::vector<double>& height, const Box2D& box,
                               const Iso3& T_W_C, const CameraIntrinsics& K, const CameraAidedOptions& o,
                               const ClusterOptions& ground);

class CameraAidedDetector final : public Detector {
 public:
  // `lidar` may be null (2D detections only).
  CameraAidedDetector(std::unique_ptr<Detector> lidar, std::unique_ptr<Detector2D> image, CameraAidedOptions options,
                      ClusterOptions ground)
      : lidar_(std::move(lidar)), image_(std::move(image)), o_(options), ground_(ground) {}
  std::vector<Detection> Detect(const FrameContext& frame) override;
  std::string name() const override { return (lidar_ ? lidar_->name() + "+" : std::string()) + image_->name(); }

 private:
  std::unique_ptr<Detector> lidar_;
  std::unique_ptr<Detector2D> image_;
  CameraAidedOptions o_;
  ClusterOptions ground_;
};

// 2D boxes read from disk (detection_2d, SPEC §8), by frame index.
class FileDetector2D final : public Detector2D {
 public:
  explicit FileDetector2D(std::map<int, std::vector<Box2D>> boxes) : boxes_(std::move(boxes)) {}
  std::vector<Box2D> Detect(const FrameContext& frame) override;
  std::string name() const override { return "file2d"; }

 private:
  std::map<int, std::vector<Box2D>> boxes_;
};

}  // namespace lidvel::detect
