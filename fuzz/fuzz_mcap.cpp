// libFuzzer target: the ROS 2 reader on arbitrary bytes as one .mcap file — the MCAP records,
// chunks (zstd, lz4), CRCs and footer (io/mcap.cpp), the topic choice, then the poses,
// extrinsics, camera info and IMU read up front and every frame decoded from CDR (Livox CustomMsg
// on /livox/lidar, PointCloud2 on /points) with its image. Seeds: fuzz/corpus/mcap (tiny files
// written by fuzz/make_mcap_seeds.py with @mcap/core and @foxglove/rosmsg2-serialization).
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/frame_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidvel::fuzz::WriteScratch("fuzz.mcap", data, size);
  for (const char* lidar : {"/livox/lidar", "/points"}) {
    lidvel::io::BagOptions o;
    o.lidar_topic = lidar;
    lidvel::fuzz::ReadEveryFrame([&] { return lidvel::io::OpenBags({path}, o); });
  }
  return 0;
}
