#pragma once
// PCD files as named columns: the frame files carry x y z intensity t line, the corrected clouds
// x y z intensity t index track, and other tools' files carry whatever they carry. Written
// through PCL's writer (pcd.cpp, the only file including PCL's I/O headers); read by lidvel's
// own reader (pcd_read.cpp), which checks every header value before trusting it.
#include <cstdint>
#include <string>
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::io {

enum class PcdType { kFloat32, kFloat64, kUint8, kUint32, kInt32 };

struct PcdColumn {
  std::string name;
  PcdType type = PcdType::kFloat32;
  std::vector<double> values;   // exact for every type listed above
};

// Binary PCD, written atomically (temporary name, then rename).
void WritePcd(const std::string& path, const std::vector<PcdColumn>& columns);
// A PCD v0.7 file (ascii, binary, binary_compressed); every field of count 1 becomes a column.
// InputError naming the file and header field on anything malformed: no FIELDS line, sizes that
// disagree, WIDTH × HEIGHT too large, POINTS or the data size not matching WIDTH × HEIGHT.
std::vector<PcdColumn> ReadPcd(const std::string& path);
// The same from the file's bytes; `name` is the file named in errors (the fuzz target's entry).
std::vector<PcdColumn> ParsePcd(const std::string& bytes, const std::string& name);
// The columns every lidvel cloud starts with: x y z intensity t, float32.
std::vector<PcdColumn> PointColumns(const PointCloud& cloud);
const PcdColumn* FindColumn(const std::vector<PcdColumn>& columns, const std::string& name);

}  // namespace lidvel::io
