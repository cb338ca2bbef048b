#pragma once
// A recording of ROS messages, whatever holds it: ROS 1 bags (io/bag_reader.cpp, through Debian's
// rosbag_storage) or a ROS 2 recording — a rosbag2 directory of .mcap or .db3 files, or a single
// .mcap (io/ros2_reader.cpp). It lists its topics and hands out each message's serialized bytes;
// io/recording_source.cpp turns any recording into the same frame stream (SPEC §9), decoding the
// bytes with io/ros_messages.hpp in the recording's wire format.
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "io/wire.hpp"

namespace lidvel::io {

// What the files hold, per topic, over all of them.
struct TopicStat {
  std::string type;       // ROS 1 spelling ("sensor_msgs/Imu"), also for a ROS 2 recording
  std::string recorded;   // the type as the recording names it ("sensor_msgs/msg/Imu")
  std::string md5;        // ROS 1: the definition's MD5; ROS 2: empty
  size_t count = 0;
  int64_t begin_ns = std::numeric_limits<int64_t>::max(), end_ns = std::numeric_limits<int64_t>::min();   // record times
};

// A message of a topic: which file, its position in that file's topic, the slot to read it.
struct MessageRef {
  size_t file = 0;
  size_t index = 0;
  int64_t stamp_ns = 0;   // filled by the caller (header stamp)
  size_t slot = 0;
};

class Recording {
 public:
  virtual ~Recording() = default;
  virtual const char* kind() const = 0;   // run.json's input kind: "bag", "rosbag2", "mcap"
  virtual Wire wire() const = 0;
  virtual const std::vector<std::string>& paths() const = 0;
  virtual const std::map<std::string, TopicStat>& stats() const = 0;
  // Every message of a topic, file by file, in record order within a file.
  virtual std::vector<MessageRef> Index(const std::string& topic) = 0;
  // One message's bytes; a read failure is an InputError naming file, topic and message.
  virtual std::vector<uint8_t> Raw(const MessageRef& r, const std::string& topic) const = 0;
  // Files as `lidvel info` lists them ("bag: x.bag (12.3 MB)").
  virtual std::string Describe() const = 0;

  const std::string& path(const MessageRef& r) const { return paths()[r.file]; }
  static std::string Where(const MessageRef& r, const std::string& topic) {
    return "topic " + topic + " message " + std::to_string(r.index);
  }
};

// ROS 1: one or more .bag files of one split recording.
std::unique_ptr<Recording> OpenRos1Bags(const std::vector<std::string>& paths);
// ROS 2: a rosbag2 directory (metadata.yaml with .mcap or .db3 files) or one .mcap / .db3 file.
bool IsRos2Path(const std::string& path);
std::unique_ptr<Recording> OpenRos2(const std::string& path);

}  // namespace lidvel::io
