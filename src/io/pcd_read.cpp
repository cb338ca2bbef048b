// The PCD reader, written against the format's published layout rather than through PCL: PCL
// 1.13's header parser dereferences a missing FIELDS line and spins forever on a directory, so
// every check a hostile file needs is made here, before any allocation the header asks for.
// Layout (PCD v0.7): text header lines VERSION FIELDS SIZE TYPE COUNT WIDTH HEIGHT VIEWPOINT
// POINTS DATA, then the points as ascii lines, packed binary records, or binary_compressed (two
// uint32 sizes, then LZF data holding the fields one after another).
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/error.hpp"
#include "io/files.hpp"
#include "io/pcd.hpp"

namespace lidvel::io {

namespace {

// A header is a dozen short lines; a file with no DATA line in its first 64 KiB is not a PCD.
constexpr size_t kMaxHeaderBytes = 64 * 1024;
// Far above any lidar frame (a 128-beam spinning lidar makes ~2.6 M points a turn) and below
// what a 2-core test machine can hold as doubles.
constexpr uint64_t kMaxPoints = 100'000'000;
constexpr size_t kMaxFields = 256;

struct Field {
  std::string name;
  size_t size = 0;
  char type = 0;
  size_t count = 1;
  size_t offset = 0;   // within one point's packed record
};

[[noreturn]] void Fail(const std::string& name, const std::string& field, const std::string& what) {
  throw InputError(name, "", field, what);
}

// A header excerpt fit for a message (and run.json): bytes outside printable ASCII become '?'.
std::string Printable(const std::string& s) {
  std::string out = s.substr(0, 60);
  for (char& c : out)
    if (c < 0x20 || c > 0x7e) c = '?';
  return out;
}

std::vector<std::string> Tokens(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> t;
  for (std::string w; ss >> w;) t.push_back(w);
  return t;
}

uint64_t ParseCount(const std::string& name, const std::string& key, const std::string& s) {
  if (s.empty() || s.size() > 19 || s.find_first_not_of("0123456789") != std::string::npos)
    Fail(name, key, fmt::format("'{}' is not a non-negative integer", Printable(s)));
  return std::stoull(s);
}

double Decode(const uint8_t* p, const Field& f) {
  auto get = [p]<typename T>(T) {
    T x;
    std::memcpy(&x, p, sizeof(T));
    return static_cast<double>(x);
  };
  switch (f.type) {
    case 'F': return f.size == 4 ? get(float{}) : get(double{});
    case 'U':
      return f.size == 1 ? get(uint8_t{}) : f.size == 2 ? get(uint16_t{}) : f.size == 4 ? get(uint32_t{}) : get(uint64_t{});
    default: return f.size == 1 ? get(int8_t{}) : f.size == 2 ? get(int16_t{}) : f.size == 4 ? get(int32_t{}) : get(int64_t{});
  }
}

PcdType ColumnType(const Field& f) {
  if (f.type == 'F') return f.size == 8 ? PcdType::kFloat64 : PcdType::kFloat32;
  if (f.type == 'U' && f.size == 1) return PcdType::kUint8;
  if (f.type == 'U' && f.size == 4) return PcdType::kUint32;
  if (f.type == 'I' && f.size == 4) return PcdType::kInt32;
  return PcdType::kFloat32;
}

// LZF (liblzf's format, as PCL writes it): a control byte below 32 starts a literal run of
// ctrl + 1 bytes; otherwise a back reference of length (ctrl >> 5) + 2 (7 means one more length
// byte follows) at distance ((ctrl & 31) << 8) + next byte + 1. Every read and write is bounded.
bool Unlzf(const uint8_t* in, size_t in_size, uint8_t* out, size_t out_size) {
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) return false;
        len += in[ip++];
      }
      len += 2;
      if (ip >= in_size) return false;
      const size_t back = ((ctrl & 31u) << 8) + in[ip++] + 1;
      if (back > op || op + len > out_size) return false;
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];   // may overlap: byte by byte
    }
  }
  return op == out_size;
}

}  // namespace

namespace {

// The header as read: one keyword per line, '#' comments, ended by the DATA line.
struct PcdHeader {
  std::vector<Field> fields;
  std::vector<std::string> sizes, types, counts;
  uint64_t width = 0, height = 0, points = 0;
  bool have_fields = false, have_width = false, have_height = false, have_points = false;
  std::string data;
  size_t pos = 0;      // the first byte after the DATA line
};

void ParseHeaderLine(const std::string& name, const std::string& line, int line_no, PcdHeader& h) {
  const std::vector<std::string> t = Tokens(line);
  if (t.empty() || t[0][0] == '#') return;
  const std::string& key = t[0];
  const std::vector<std::string> rest(t.begin() + 1, t.end());
  if (key == "VERSION" || key == "VIEWPOINT") return;
  if (key == "FIELDS" || key == "COLUMNS") {
    if (rest.empty() || rest.size() > kMaxFields) Fail(name, "FIELDS", fmt::format("expected 1 to {} field names", kMaxFields));
    for (const std::string& n : rest) h.fields.push_back(Field{n});
    h.have_fields = true;
  } else if (key == "SIZE") {
    h.sizes = rest;
  } else if (key == "TYPE") {
    h.types = rest;
  } else if (key == "COUNT") {
    h.counts = rest;
  } else if (key == "WIDTH" && rest.size() == 1) {
    h.width = ParseCount(name, "WIDTH", rest[0]);
    h.have_width = true;
  } else if (key == "HEIGHT" && rest.size() == 1) {
    h.height = ParseCount(name, "HEIGHT", rest[0]);
    h.have_height = true;
  } else if (key == "POINTS" && rest.size() == 1) {
    h.points = ParseCount(name, "POINTS", rest[0]);
    h.have_points = true;
  } else if (key == "DATA" && rest.size() == 1) {
    h.data = rest[0];
    if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
      Fail(name, "DATA", fmt::format("'{}' is not ascii, binary or binary_compressed", Printable(h.data)));
  } else {
    Fail(name, "", fmt::format("header line {} '{}': unknown keyword or wrong number of values: not a PCD file", line_no, Printable(line)));
  }
}

PcdHeader ParseHeader(const std::string& bytes, const std::string& name) {
  PcdHeader h;
  int line_no = 0;
  while (h.data.empty()) {
    if (h.pos >= bytes.size() || h.pos > kMaxHeaderBytes)
      Fail(name, "DATA", line_no == 0 ? "empty file, not a PCD" : "no DATA line: not a PCD file (or a truncated header)");
    size_t end = bytes.find('\n', h.pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(h.pos, std::min(end - h.pos, kMaxHeaderBytes));
    h.pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos) Fail(name, "", fmt::format("header line {} holds a NUL byte: not a PCD file", line_no));
    ParseHeaderLine(name, line, line_no, h);
  }
  if (!h.have_fields) Fail(name, "FIELDS", "missing header line: not a PCD file");
  if (!h.have_width) Fail(name, "WIDTH", "missing header line");
  if (!h.have_height) h.height = 1;
  return h;
}

// Each field's type, size, count and offset in a point record; the record's size.
size_t LayOutFields(const std::string& name, PcdHeader& h) {
  if (h.sizes.size() != h.fields.size()) Fail(name, "SIZE", fmt::format("{} sizes for {} fields", h.sizes.size(), h.fields.size()));
  if (h.types.size() != h.fields.size()) Fail(name, "TYPE", fmt::format("{} types for {} fields", h.types.size(), h.fields.size()));
  if (!h.counts.empty() && h.counts.size() != h.fields.size())
    Fail(name, "COUNT", fmt::format("{} counts for {} fields", h.counts.size(), h.fields.size()));
  size_t point_step = 0;
  for (size_t i = 0; i < h.fields.size(); ++i) {
    Field& f = h.fields[i];
    const uint64_t size = ParseCount(name, "SIZE", h.sizes[i]);
    if (h.types[i].size() != 1 || std::string("FIU").find(h.types[i][0]) == std::string::npos)
      Fail(name, "TYPE", fmt::format("'{}' for field '{}' is not F, I or U", Printable(h.types[i]), Printable(f.name)));
    f.type = h.types[i][0];
    if (!(size == 1 || size == 2 || size == 4 || size == 8) || (f.type == 'F' && size < 4))
      Fail(name, "SIZE", fmt::format("{} bytes is not a valid size for a {} field '{}'", size, f.type, Printable(f.name)));
    f.size = size;
    const uint64_t count = h.counts.empty() ? 1 : ParseCount(name, "COUNT", h.counts[i]);
    if (count < 1 || count > 4096) Fail(name, "COUNT", fmt::format("count {} of field '{}' is outside [1, 4096]", count, Printable(f.name)));
    f.count = count;
    f.offset = point_step;
    point_step += f.size * f.count;
  }
  return point_step;
}

// The binary points as packed records of point_step bytes (the compressed block unpacked into
// `records`, which *src then points into); checks the data's size against the header.
void BinaryRecords(const std::string& name, const PcdHeader& h, size_t n, size_t point_step, size_t body, const uint8_t*& src,
                   std::vector<uint8_t>& records) {
  if (h.data == "binary") {
    if (body < n * point_step)
      Fail(name, "POINTS", fmt::format("{} points of {} bytes need {} data bytes, the file holds {}", n, point_step, n * point_step, body));
    // PCL's writer pads its files with zero bytes to a page; anything else after the points is
    // data the header does not count (POINTS made smaller), refused rather than dropped.
    for (size_t i = n * point_step; i < body; ++i)
      if (src[i] != 0)
        Fail(name, "POINTS", fmt::format("{} points of {} bytes need {} data bytes, the file holds {} (non-zero bytes after the last point)",
                                         n, point_step, n * point_step, body));
    return;
  }
  if (body < 8) Fail(name, "DATA", "binary_compressed data shorter than its 8-byte size prefix");
  uint32_t packed = 0, unpacked = 0;
  std::memcpy(&packed, src, 4);
  std::memcpy(&unpacked, src + 4, 4);
  if (unpacked != n * point_step)
    Fail(name, "POINTS", fmt::format("{} points of {} bytes need {} bytes, the compressed block holds {}", n, point_step, n * point_step, unpacked));
  // LZF expands a 3-byte back reference to at most 264 bytes: a block claiming more than that
  // ratio is corrupt, and must not make us allocate what it claims.
  if (unpacked > 88.0 * packed + 64) Fail(name, "DATA", fmt::format("compressed block of {} bytes cannot hold {} bytes", packed, unpacked));
  if (packed > body - 8) Fail(name, "DATA", fmt::format("compressed block of {} bytes but only {} follow", packed, body - 8));
  std::vector<uint8_t> soa(unpacked);
  if (unpacked > 0 && !Unlzf(src + 8, packed, soa.data(), soa.size())) Fail(name, "DATA", "corrupt compressed data");
  // The compressed block holds each field's values for all points, one field after another.
  records.resize(n * point_step);
  size_t at = 0;
  for (const Field& f : h.fields) {
    const size_t w = f.size * f.count;
    for (size_t i = 0; i < n; ++i, at += w) std::memcpy(records.data() + i * point_step + f.offset, soa.data() + at, w);
  }
  src = records.data();
}

// The ascii points: one line a point, `elements` numbers each; the kept fields' values to `out`.
void ReadAsciiPoints(const std::string& bytes, const std::string& name, const PcdHeader& h, size_t n, size_t elements,
                     const std::vector<size_t>& which, std::vector<PcdColumn>& out) {
  size_t at = std::min(h.pos, bytes.size());
  size_t row = 0;
  std::vector<double> values(elements);
  while (at < bytes.size()) {
    size_t end = bytes.find('\n', at);
    if (end == std::string::npos) end = bytes.size();
    const std::string line = bytes.substr(at, end - at);
    at = end + 1;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (row >= n) Fail(name, "POINTS", fmt::format("more than the header's {} points in the ascii data", n));
    const std::vector<std::string> t = Tokens(line);
    if (t.size() != elements) Fail(name, fmt::format("point {}", row), fmt::format("{} values, the fields need {}", t.size(), elements));
    for (size_t e = 0; e < elements; ++e) {
      const char* b = t[e].c_str();
      char* stop = nullptr;
      values[e] = std::strtod(b, &stop);
      if (stop == b || *stop != '\0') Fail(name, fmt::format("point {}", row), fmt::format("'{}' is not a number", Printable(t[e])));
    }
    size_t e0 = 0, col = 0;
    for (size_t i = 0; i < h.fields.size(); e0 += h.fields[i].count, ++i)
      if (col < which.size() && which[col] == i) out[col++].values[row] = values[e0];
    ++row;
  }
  if (row != n) Fail(name, "POINTS", fmt::format("header says {} points, the ascii data holds {}", n, row));
}

}  // namespace

std::vector<PcdColumn> ParsePcd(const std::string& bytes, const std::string& name) {
  PcdHeader h = ParseHeader(bytes, name);
  const size_t point_step = LayOutFields(name, h);
  // WIDTH × HEIGHT in 128 bits: a product that overflows 64 bits must not wrap to a small size.
  const unsigned __int128 n128 = static_cast<unsigned __int128>(h.width) * h.height;
  if (n128 > kMaxPoints)
    Fail(name, "WIDTH", fmt::format("WIDTH {} × HEIGHT {} is more than {} points", h.width, h.height, kMaxPoints));
  const size_t n = static_cast<size_t>(n128);
  if (h.have_points && h.points != n)
    Fail(name, "POINTS", fmt::format("POINTS {} differs from WIDTH {} × HEIGHT {} = {}", h.points, h.width, h.height, n));
  std::vector<uint8_t> records;
  const size_t body = bytes.size() >= h.pos ? bytes.size() - h.pos : 0;
  const uint8_t* src = reinterpret_cast<const uint8_t*>(bytes.data()) + std::min(h.pos, bytes.size());
  if (h.data != "ascii") BinaryRecords(name, h, n, point_step, body, src, records);
  size_t elements = 0;
  for (const Field& f : h.fields) elements += f.count;
  // Each ascii value takes at least a digit and a separator.
  if (h.data == "ascii" && n > 0 && n * elements * 2 > body + 1)
    Fail(name, "POINTS", fmt::format("header says {} points, the ascii data is only {} bytes", n, body));
  std::vector<PcdColumn> out;
  std::vector<size_t> which;   // field index of each column
  for (size_t i = 0; i < h.fields.size(); ++i) {
    if (h.fields[i].count != 1 || h.fields[i].name == "_") continue;
    for (const PcdColumn& c : out)
      if (c.name == h.fields[i].name) Fail(name, "FIELDS", fmt::format("field '{}' appears twice", Printable(h.fields[i].name)));
    PcdColumn c;
    c.name = h.fields[i].name;
    c.type = ColumnType(h.fields[i]);
    c.values.resize(n);
    out.push_back(std::move(c));
    which.push_back(i);
  }
  if (h.data == "ascii") {
    ReadAsciiPoints(bytes, name, h, n, elements, which, out);
    return out;
  }
  for (size_t c = 0; c < out.size(); ++c) {
    const Field& f = h.fields[which[c]];
    for (size_t i = 0; i < n; ++i) out[c].values[i] = Decode(src + i * point_step + f.offset, f);
  }
  return out;
}

std::vector<PcdColumn> ReadPcd(const std::string& path) {
  CheckRegularFile(path, "", "");
  // kMaxPoints points of a few dozen bytes each: a bigger file is not a lidar frame.
  constexpr uintmax_t kMaxFileBytes = uintmax_t{1} << 32;
  if (const uintmax_t bytes = std::filesystem::file_size(path); bytes > kMaxFileBytes)
    throw InputError(path, "", "", fmt::format("{} bytes: larger than the {} a PCD frame may hold", bytes, kMaxFileBytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "", "cannot open file");
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) throw InputError(path, "", "", "read error");
  return ParsePcd(bytes, path);
}

}  // namespace lidvel::io
