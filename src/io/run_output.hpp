#pragma once
// The run output directory (SPEC §6): tracks.csv, clouds/NNNNNN.pcd, run.json.
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/pipeline.hpp"

namespace lidvel::io {

struct TrackRow {
  int frame = 0;
  double t = 0;
  int track_id = 0;
  std::string cls;
  Box3 box;
  Vec3 velocity = Vec3::Zero();
  Mat3 covariance = Mat3::Zero();
  Box3 refit;
  bool corrected = false;
  double yaw_rate = 0, yaw_rate_variance = 0;   // optional columns yaw_rate, cww (0 when absent)
};

std::string TracksCsvHeader();
// origin_ns ≠ 0 (an input with epoch stamps): `t` is written as the absolute time with
// nanosecond digits (SPEC §9); 0: the relative time as it is.
std::string TracksCsvRows(const pipeline::FrameResult& r, int64_t origin_ns = 0);
std::vector<TrackRow> ReadTracksCsv(const std::string& path);

struct CorrectedCloud {
  std::vector<Vec3> xyz;
  std::vector<uint32_t> index;
  std::vector<int32_t> track;
};
// index: each point's position in the input message or file when points were dropped on reading
// (Livox tag filter); empty: point i is input point i.
void WriteCorrectedCloud(const std::string& path, const pipeline::FrameResult& r, const std::vector<uint32_t>& index = {});
CorrectedCloud ReadCorrectedCloud(const std::string& path);

}  // namespace lidvel::io
