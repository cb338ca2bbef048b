#pragma once
// Reading and writing per-frame 3D detections in the published dataset's detection_3d YAML
// (SPEC §8), from DATASET/detections/NNNNNN.yaml.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "detect/file_detector.hpp"

namespace lidvel::io {

std::vector<detect::CornerBox> ReadDetection3dYaml(const std::string& path);
std::string Detection3dYaml(const std::vector<detect::CornerBox>& boxes);
// Every frame's file under `dir` named NNNNNN.yaml (frame index); InputError names file and key.
std::map<int, std::vector<detect::CornerBox>> ReadDetectionDirectory(const std::filesystem::path& dir);

}  // namespace lidvel::io
