#include "io/pcd.hpp"

#include <cstring>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include "common/error.hpp"
#include "io/files.hpp"

namespace lidvel::io {

namespace {

uint8_t PclType(PcdType t) {
  switch (t) {
    case PcdType::kFloat32: return pcl::PCLPointField::FLOAT32;
    case PcdType::kFloat64: return pcl::PCLPointField::FLOAT64;
    case PcdType::kUint8: return pcl::PCLPointField::UINT8;
    case PcdType::kUint32: return pcl::PCLPointField::UINT32;
    case PcdType::kInt32: return pcl::PCLPointField::INT32;
  }
  return pcl::PCLPointField::FLOAT32;
}

size_t TypeSize(uint8_t t) {
  switch (t) {
    case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
    case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
    case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: case pcl::PCLPointField::FLOAT32: return 4;
    default: return 8;
  }
}

template <typename T>
void Put(uint8_t* dst, double v) {
  const T x = static_cast<T>(v);
  std::memcpy(dst, &x, sizeof(T));
}

}  // namespace

void WritePcd(const std::string& path, const std::vector<PcdColumn>& columns) {
  pcl::PCLPointCloud2 cloud;
  const size_t n = columns.empty() ? 0 : columns.front().values.size();
  uint32_t offset = 0;
  for (const PcdColumn& c : columns) {
    if (c.values.size() != n) throw std::logic_error("WritePcd: column " + c.name + " has a different length");
    pcl::PCLPointField f;
    f.name = c.name;
    f.offset = offset;
    f.datatype = PclType(c.type);
    f.count = 1;
    offset += static_cast<uint32_t>(TypeSize(f.datatype));
    cloud.fields.push_back(f);
  }
  cloud.width = static_cast<uint32_t>(n);
  cloud.height = 1;
  cloud.point_step = offset;
  cloud.row_step = offset * cloud.width;
  cloud.is_dense = true;
  cloud.data.resize(static_cast<size_t>(cloud.row_step));
  for (size_t ci = 0; ci < columns.size(); ++ci) {
    const uint8_t t = cloud.fields[ci].datatype;
    for (size_t i = 0; i < n; ++i) {
      uint8_t* dst = cloud.data.data() + i * offset + cloud.fields[ci].offset;
      const double v = columns[ci].values[i];
      switch (t) {
        case pcl::PCLPointField::FLOAT32: Put<float>(dst, v); break;
        case pcl::PCLPointField::FLOAT64: Put<double>(dst, v); break;
        case pcl::PCLPointField::UINT8: Put<uint8_t>(dst, v); break;
        case pcl::PCLPointField::UINT32: Put<uint32_t>(dst, v); break;
        default: Put<int32_t>(dst, v); break;
      }
    }
  }
  WriteFileAtomic(path, [&](const fs::path& tmp) {
    pcl::PCDWriter writer;
    if (n == 0) {
      // PCL refuses to write an empty binary cloud; an empty frame is still a valid file.
      if (writer.writeASCII(tmp.string(), cloud) < 0) throw InputError(path, "", "", "PCD write failed");
    } else if (writer.writeBinary(tmp.string(), cloud) < 0) {
      throw InputError(path, "", "", "PCD write failed");
    }
  });
}

std::vector<PcdColumn> PointColumns(const PointCloud& c) {
  std::vector<PcdColumn> cols = {{"x", PcdType::kFloat32, {}}, {"y", PcdType::kFloat32, {}}, {"z", PcdType::kFloat32, {}},
                                 {"intensity", PcdType::kFloat32, {}}, {"t", PcdType::kFloat32, {}}};
  for (auto& col : cols) col.values.resize(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    cols[0].values[i] = c.xyz[i].x();
    cols[1].values[i] = c.xyz[i].y();
    cols[2].values[i] = c.xyz[i].z();
    cols[3].values[i] = c.intensity[i];
    cols[4].values[i] = c.t[i];
  }
  return cols;
}

const PcdColumn* FindColumn(const std::vector<PcdColumn>& columns, const std::string& name) {
  for (const PcdColumn& c : columns)
    if (c.name == name) return &c;
  return nullptr;
}

}  // namespace lidvel::io
