#pragma once
// Reading and writing per-frame detections in the published dataset's YAML (SPEC §8): 3D boxes
// (detection_3d) from DATASET/detections/NNNNNN.yaml, 2D boxes (detection_2d) from
// DATASET/detections_2d/, each file named by its frame index (NNNNNN.yaml) or, as the published
// dataset names them, by the image time (SSSSSSSSSS?NNNNNNNNN.yaml).
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "detect/detection2d.hpp"
#include "detect/file_detector.hpp"

namespace lidvel::io {

std::vector<detect::CornerBox> ReadDetection3dYaml(const std::string& path);
std::string Detection3dYaml(const std::vector<detect::CornerBox>& boxes);

std::vector<detect::Box2D> ReadDetection2dYaml(const std::string& path);
std::string Detection2dYaml(const std::vector<detect::Box2D>& boxes);

// The frame a detection file belongs to: its name is the frame index, or an image time
// (10-digit seconds, one separator, 9-digit nanoseconds) matched to the frame whose t0 is nearest
// within half a frame period. Nothing when the time matches no frame; InputError for other names.
std::optional<int> DetectionFileFrame(const std::filesystem::path& file, const std::vector<std::pair<int, double>>& frame_t0,
                                      double frame_period_s);

// Every file under `dir` (3D boxes, frame-index or image-time names); InputError names file and key.
// With `bad_frames`, a file that does not parse costs only its frame: its error is stored under
// the frame's number (the run skips that frame) instead of thrown.
std::map<int, std::vector<detect::CornerBox>> ReadDetectionDirectory(const std::filesystem::path& dir,
                                                                     const std::vector<std::pair<int, double>>& frame_t0 = {},
                                                                     double frame_period_s = 0.1,
                                                                     std::map<int, std::string>* bad_frames = nullptr);

struct Detection2dDirectory {
  std::map<int, std::vector<detect::Box2D>> boxes;
  int unmatched_files = 0;   // image times with no lidar frame (skipped and counted)
  std::map<int, std::string> bad_frames;   // frame → the error of its unreadable file (the run skips the frame)
};
Detection2dDirectory ReadDetection2dDirectory(const std::filesystem::path& dir, const std::vector<std::pair<int, double>>& frame_t0,
                                              double frame_period_s);

}  // namespace lidvel::io
