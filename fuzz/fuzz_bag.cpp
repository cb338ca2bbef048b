// libFuzzer target: the ROS 1 bag reader on arbitrary bytes — opening (rosbag_storage's index),
// the topic choice, the poses, extrinsics and camera info read up front, then every frame
// decoded (Livox CustomMsg or PointCloud2) with its image. Seeds: fuzz/corpus/bag (tiny bags
// written by fuzz/make_bag_seeds.py with python3-rosbag).
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/frame_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidvel::fuzz::WriteScratch("fuzz.bag", data, size);
  lidvel::fuzz::ReadEveryFrame([&] { return lidvel::io::OpenBags({path}, lidvel::io::BagOptions{}); });
  return 0;
}
