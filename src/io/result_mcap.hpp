#pragma once
// OUT/result.mcap (SPEC §9, issue: ROS 2 recordings): the topics of io/result_messages.hpp as ROS 2
// messages — CDR, with their ros2msg schemas (ROS 2 Humble definitions, every dependency included)
// — in an MCAP file with the "ros2" profile, so that Foxglove opens it directly
// (docs/foxglove_layout.json shows it). Written when the input is a ROS 2 recording, or on request
// (--output-format mcap) for any input; under a temporary name renamed by Close().
#include <filesystem>
#include <memory>
#include <string>

#include "pipeline/pipeline.hpp"

namespace lidvel::io {

class ResultMcapWriter {
 public:
  ResultMcapWriter(const std::filesystem::path& path, int64_t origin_ns, std::string world_frame = "map",
                   std::string base_frame = "base_link");
  ~ResultMcapWriter();
  ResultMcapWriter(const ResultMcapWriter&) = delete;
  ResultMcapWriter& operator=(const ResultMcapWriter&) = delete;
  void Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The ros2msg schema text of a type lidvel writes ("sensor_msgs/msg/PointCloud2", …): its
// definition, then each dependency under a "MSG: pkg/Name" line, as rosbag2 stores it.
std::string Ros2SchemaText(const std::string& type);

}  // namespace lidvel::io
