#pragma once
// PCD files through PCL's reader and writer, as named columns: the frame files carry
// x y z intensity t line, the corrected clouds x y z intensity t index track, and other tools'
// files carry whatever they carry. This is the only file that includes PCL's I/O headers.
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
// Any PCD PCL reads (ascii, binary, binary_compressed); every field of count 1 becomes a column.
std::vector<PcdColumn> ReadPcd(const std::string& path);
// The columns every lidvel cloud starts with: x y z intensity t, float32.
std::vector<PcdColumn> PointColumns(const PointCloud& cloud);
const PcdColumn* FindColumn(const std::vector<PcdColumn>& columns, const std::string& name);

}  // namespace lidvel::io
