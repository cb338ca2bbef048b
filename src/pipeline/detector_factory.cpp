// The detector of a run, chosen once from the options and what the input provides.
#include <stdexcept>

#include "detect/camera_aided.hpp"
#include "detect/cluster.hpp"
#include "detect/file_detector.hpp"
#include "detect/onnx_detector.hpp"
#include "detect/oracle.hpp"
#include "pipeline/pipeline.hpp"

namespace lidvel::pipeline {

std::unique_ptr<detect::Detector> MakeDetector(const PipelineOptions& o, const DetectorInputs& in) {
  std::unique_ptr<detect::Detector> lidar;
  std::string source_2d = o.detector_2d;
  if (o.detector == "oracle") {
    if (!in.truth || in.truth->empty())
      throw std::invalid_argument("the oracle detector needs ground truth (gt/objects.csv); use --detector cluster");
    lidar = std::make_unique<detect::OracleDetector>(Trajectories(*in.truth), o.oracle);
  } else if (o.detector == "cluster") {
    lidar = std::make_unique<detect::ClusterDetector>(o.cluster);
  } else if (o.detector == "file") {
    if (!in.boxes && !in.boxes_2d)
      throw std::invalid_argument("the file detector needs the dataset's detections/ (3D) or detections_2d/ directory");
    if (in.boxes) {
      if (!in.poses) throw std::invalid_argument("the file detector needs the poses");
      lidar = std::make_unique<detect::FileDetector>(*in.boxes, in.poses, in.T_B_L);
    }
    if (source_2d == "none" && in.boxes_2d) source_2d = "file";
  } else if (o.detector == "onnx") {
    if (source_2d == "none") source_2d = "onnx";
  } else {
    throw std::invalid_argument("unknown detector '" + o.detector + "' (known: oracle, cluster, file, onnx)");
  }
  if (source_2d == "none") return lidar;
  if (!in.has_camera) throw std::invalid_argument("2D detections need a camera (dataset.yaml has none)");
  std::unique_ptr<detect::Detector2D> image;
  if (source_2d == "file") {
    if (!in.boxes_2d) throw std::invalid_argument("detector_2d file needs the dataset's detections_2d/ directory");
    image = std::make_unique<detect::FileDetector2D>(*in.boxes_2d);
  } else {
    if (!in.onnx_model) throw std::invalid_argument("the onnx detector needs a model: --onnx-model PATH");
    image = std::make_unique<detect::OnnxDetector2D>(o.onnx, *in.onnx_model);
  }
  return std::make_unique<detect::CameraAidedDetector>(std::move(lidar), std::move(image), o.camera_aided, o.cluster);
}

}  // namespace lidvel::pipeline
