#pragma once
// The paper authors' published layout (SPEC §8) as an input of `run`: rgb_img/, pcd/ (a folder
// per frame named SSSSSSSSSS_NNNNNNNNN holding one PCD per lidar of the hub, each named by its
// 19-digit nanosecond time), global_pose.yaml, config.yaml, detection_2d/ and detection_3d/.
//
// Read as the authors' own code reads it (ISEE-Technology/lidar-with-velocity, src/main.cpp and
// src/frame.cpp): the PCDs of a frame are concatenated in name order, already in the common lidar
// frame (their code applies no lidar_lidar_extrinsic to them); their points carry no time, which is
// reconstructed as that code did — point i of a file of N points at (file time − frame time) +
// i · period / N, uniform in file order: an approximation, flagged in run.json. global_pose.yaml
// holds T_W_B per frame (16 numbers, row-major) with B the INS (APX-15) frame; config.yaml's
// lidar_to_apx_extrinsic is T_B_L and camera_extrinsic T_C_L, camera_intrinsic K row-major,
// imageCols × imageRows the image size.
#include <memory>
#include <string>

#include "io/frame_source.hpp"

namespace lidvel::io {

bool IsPublishedLayout(const std::string& path);   // a directory with pcd/ and global_pose.yaml
std::unique_ptr<FrameSource> OpenPublishedLayout(const std::string& dir);

// "SSSSSSSSSS?NNNNNNNNN" (10-digit seconds, one separator, 9 digits) or 19 digits → ns since the
// epoch; false for any other text.
bool ParseNameTime(const std::string& stem, int64_t* ns);

}  // namespace lidvel::io
