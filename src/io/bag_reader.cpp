// ROS 1 bags as a Recording (io/recording.hpp). One of the two files that include ROS headers
// (with io/result_bag.cpp): Debian's rosbag_storage reads the bag (chunks, compression, index).
// The messages themselves are decoded by io/ros_messages.cpp from their serialized bytes, every
// length checked against the bytes there (roscpp's generated deserializers resize a vector to the
// length a message claims before they check the bytes exist: fuzz/fuzz_bag).
#include <bzlib.h>
#include <roslz4/lz4s.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <set>

#include "common/error.hpp"
#include "io/files.hpp"
#include "io/recording.hpp"

namespace lidvel::io {

namespace {

int64_t StampNs(const ros::Time& t) { return static_cast<int64_t>(t.sec) * 1000000000 + t.nsec; }

std::vector<uint8_t> RawBytes(const rosbag::MessageInstance& m) {
  std::vector<uint8_t> buf(m.size());
  ros::serialization::OStream os(buf.data(), static_cast<uint32_t>(buf.size()));
  m.write(os);
  return buf;
}

// The record structure of a ROS 1 bag (format 2.0: "#ROSBAG V2.0\n", then records of
// <header_len u32><header: fields <len u32>name=value><data_len u32><data>), checked before
// rosbag_storage opens the file: Debian's rosbag trusts every length and offset (fuzz/fuzz_bag
// found a record claiming a 3 GB header in a 22 kB file, and index offsets that made it read past
// a chunk). Checked: every record and header field fits where it is; the bag header's index
// position lies in the file; each chunk's content (decompressed: none, bz2, lz4) is whole records
// of its declared size; every index entry points at a record start inside the chunk before it;
// every chunk info points at a chunk; a connection's data is a field list.
class BagStructure {
 public:
  explicit BagStructure(std::string path) : path_(std::move(path)) {}

  // Streams the file (records read one at a time; only chunk, index and connection data held).
  void Check() {
    std::ifstream in(path_, std::ios::binary);
    const uint64_t size = fs::file_size(path_);
    char magic[13] = {};
    in.read(magic, sizeof magic);
    if (in.gcount() != 13 || std::string(magic, 13) != "#ROSBAG V2.0\n")
      throw InputError(path_, "", "version", "not a ROS 1 bag of format 2.0 (no '#ROSBAG V2.0' line)");
    std::vector<uint64_t> chunk_info_pos;
    std::string buf;
    for (uint64_t at = 13; at < size;) {
      const std::string where = fmt::format("record at byte {}", at);
      // The record's two lengths and header, then its data when it is checked.
      auto read = [&](uint64_t pos, uint64_t n, const char* field) {
        buf.resize(n);
        in.seekg(static_cast<std::streamoff>(pos));
        in.read(buf.data(), static_cast<std::streamsize>(n));
        if (static_cast<uint64_t>(in.gcount()) != n) throw Fail(where, field, std::string("the file ends inside a record") + kTruncated);
      };
      read(at, 4, "header_len");
      const uint64_t hl = Le32(buf.data());
      if (hl > size - at - 4 || size - at - 4 - hl < 4)
        throw Fail(where, "header_len", fmt::format("{} bytes: beyond the end of the file{}", hl, kTruncated));
      read(at + 4, hl + 4, "header");
      Record r;
      r.where = where;
      r.fields = Fields(buf.data(), hl, where);
      r.data_len = Le32(buf.data() + hl);
      if (r.data_len > size - at - 8 - hl)
        throw Fail(where, "data_len", fmt::format("{} bytes: beyond the end of the file{}", r.data_len, kTruncated));
      r.end = at + 8 + hl + r.data_len;
      const char op = Op(r);
      if (op == 0x04 || op == 0x05 || op == 0x06 || op == 0x07) {
        read(at + 8 + hl, r.data_len, "data");
        r.data = buf.data();
      }
      if (op == 0x03) {
        if (U(r, "index_pos", 8) > size)
          throw Fail(where, "index_pos", fmt::format("{} is beyond the end of the file ({} bytes){}", U(r, "index_pos", 8), size, kTruncated));
      } else if (op == 0x05) {
        chunks_.insert(at);
        CheckChunk(r);
      } else if (op == 0x04) {
        CheckIndex(r);
      } else if (op == 0x06) {
        chunk_info_pos.push_back(U(r, "chunk_pos", 8));
        if (r.data_len != 8 * U(r, "count", 4)) throw Fail(where, "count", "does not match the data length");
      } else if (op == 0x07) {
        Fields(r.data, r.data_len, where);
      }
      at = r.end;
    }
    for (uint64_t pos : chunk_info_pos)
      if (!chunks_.count(pos)) throw Fail("chunk info", "chunk_pos", fmt::format("{} is not the start of a chunk", pos));
  }

 private:
  static constexpr const char* kTruncated = " (truncated? a recording cut short may be repaired with `rosbag reindex`)";
  struct Record {
    std::map<std::string, std::string> fields;
    const char* data = nullptr;
    uint64_t data_len = 0, end = 0;
    std::string where;
  };

  InputError Fail(const std::string& where, const std::string& field, const std::string& what) const {
    return InputError(path_, where, field, what);
  }
  static uint32_t Le32(const char* p) {
    uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }
  std::map<std::string, std::string> Fields(const char* p, uint64_t n, const std::string& where) const {
    std::map<std::string, std::string> f;
    for (uint64_t k = 0; k < n;) {
      if (n - k < 4) throw Fail(where, "header", "a field length runs past the header");
      const uint32_t len = Le32(p + k);
      if (len > n - k - 4) throw Fail(where, "header", fmt::format("a field of {} bytes runs past the header", len));
      const std::string field(p + k + 4, len);
      const size_t eq = field.find('=');
      if (eq == std::string::npos) throw Fail(where, "header", "a field without '='");
      f[field.substr(0, eq)] = field.substr(eq + 1);
      k += 4 + len;
    }
    return f;
  }
  // A record inside a chunk's content.
  Record ReadRecord(const std::string& buf, uint64_t at, const std::string& where) const {
    if (buf.size() - at < 4) throw Fail(where, "header_len", "the chunk ends inside a record");
    const uint64_t hl = Le32(buf.data() + at);
    if (hl > buf.size() - at - 4 || buf.size() - at - 4 - hl < 4)
      throw Fail(where, "header_len", fmt::format("{} bytes: beyond the end of the chunk", hl));
    Record r;
    r.where = where;
    r.fields = Fields(buf.data() + at + 4, hl, where);
    r.data_len = Le32(buf.data() + at + 4 + hl);
    if (r.data_len > buf.size() - at - 8 - hl) throw Fail(where, "data_len", fmt::format("{} bytes: beyond the end of the chunk", r.data_len));
    r.data = buf.data() + at + 8 + hl;
    r.end = at + 8 + hl + r.data_len;
    return r;
  }
  char Op(const Record& r) const {
    const auto it = r.fields.find("op");
    if (it == r.fields.end() || it->second.size() != 1) throw Fail(r.where, "op", "missing or not one byte");
    return it->second[0];
  }
  uint64_t U(const Record& r, const char* name, size_t bytes) const {
    const auto it = r.fields.find(name);
    if (it == r.fields.end() || it->second.size() != bytes) throw Fail(r.where, name, "missing or of the wrong size");
    uint64_t v = 0;
    std::memcpy(&v, it->second.data(), bytes);
    return v;
  }
  void CheckChunk(const Record& r) {
    const auto c = r.fields.find("compression");
    if (c == r.fields.end()) throw Fail(r.where, "compression", "missing");
    const uint64_t raw_size = U(r, "size", 4);
    if (raw_size > (uint64_t{1} << 30)) throw Fail(r.where, "size", fmt::format("an uncompressed chunk of {} bytes", raw_size));
    std::string raw;
    if (c->second == "none") {
      raw.assign(r.data, r.data_len);
    } else if (c->second == "bz2" || c->second == "lz4") {
      raw.resize(raw_size);
      unsigned int out = static_cast<unsigned int>(raw_size);
      std::string in(r.data, r.data_len);
      const bool ok = c->second == "bz2" ? BZ2_bzBuffToBuffDecompress(raw.data(), &out, in.data(), static_cast<unsigned int>(in.size()), 0, 0) == BZ_OK
                                         : roslz4_buffToBuffDecompress(in.data(), static_cast<unsigned int>(in.size()), raw.data(), &out) == ROSLZ4_OK;
      if (!ok) throw Fail(r.where, "data", c->second + " data that does not decompress to the chunk's size");
      raw.resize(out);
    } else {
      throw Fail(r.where, "compression", "'" + c->second + "' (known: none, bz2, lz4)");
    }
    if (raw.size() != raw_size) throw Fail(r.where, "size", fmt::format("{} bytes declared, {} found", raw_size, raw.size()));
    starts_.clear();
    for (uint64_t at = 0; at < raw.size();) {
      const Record m = ReadRecord(raw, at, r.where + fmt::format(", inner record at byte {}", at));
      const char op = Op(m);
      if (op != 0x02 && op != 0x07) throw Fail(m.where, "op", "a chunk holds messages and connections only");
      if (op == 0x07) Fields(m.data, m.data_len, m.where);
      starts_.insert(static_cast<uint32_t>(at));
      at = m.end;
    }
  }
  void CheckIndex(const Record& r) const {
    const uint64_t count = U(r, "count", 4);
    if (r.data_len != 12 * count) throw Fail(r.where, "count", "does not match the data length");
    for (uint64_t k = 0; k < count; ++k)
      if (!starts_.count(Le32(r.data + 12 * k + 8))) throw Fail(r.where, "offset", "an index entry points at no record of its chunk");
  }

  std::string path_;
  std::set<uint64_t> chunks_;
  std::set<uint32_t> starts_;   // record starts in the last chunk's content
};

void CheckBagStructure(const std::string& path) { BagStructure(path).Check(); }

class Ros1Recording : public Recording {
 public:
  explicit Ros1Recording(std::vector<std::string> paths) : paths_(std::move(paths)) {
    std::sort(paths_.begin(), paths_.end());
    for (const std::string& p : paths_) {
      if (!fs::exists(p)) throw InputError(p, "", "", "bag file does not exist");
      CheckRegularFile(p, "", "bag");
      CheckBagStructure(p);
      auto bag = std::make_unique<rosbag::Bag>();
      try {
        bag->open(p, rosbag::bagmode::Read);
      } catch (const rosbag::BagUnindexedException& e) {
        throw InputError(p, "", "", std::string("the bag has no index (recording interrupted?): run `rosbag reindex ") + p + "` first");
      } catch (const std::exception& e) {
        throw InputError(p, "", "", std::string("not a readable ROS 1 bag (truncated or corrupt?): ") + e.what() +
                                        " (a recording cut short may be repaired with `rosbag reindex`)");
      }
      bags_.push_back(std::move(bag));
    }
    for (size_t b = 0; b < bags_.size(); ++b) {
      try {
        rosbag::View view(*bags_[b]);
        for (const rosbag::ConnectionInfo* c : view.getConnections()) {
          TopicStat& s = stats_[c->topic];
          if (!s.type.empty() && (s.type != c->datatype || s.md5 != c->md5sum))
            throw InputError(paths_[b], "topic " + c->topic, "type",
                             fmt::format("{} here but {} in another bag of the recording", c->datatype, s.type));
          s.type = s.recorded = c->datatype;
          s.md5 = c->md5sum;
        }
        for (auto& [topic, s] : stats_) {
          rosbag::View tv(*bags_[b], rosbag::TopicQuery(topic));
          if (tv.size() == 0) continue;
          s.count += tv.size();
          s.begin_ns = std::min(s.begin_ns, StampNs(tv.getBeginTime()));
          s.end_ns = std::max(s.end_ns, StampNs(tv.getEndTime()));
        }
      } catch (const rosbag::BagException& e) {
        throw InputError(paths_[b], "", "", std::string("cannot read the bag's index (truncated or corrupt?): ") + e.what());
      }
    }
  }
  const char* kind() const override { return "bag"; }
  Wire wire() const override { return Wire::kRos1; }
  const std::vector<std::string>& paths() const override { return paths_; }
  const std::map<std::string, TopicStat>& stats() const override { return stats_; }
  std::string Describe() const override {
    std::string s;
    for (const std::string& p : paths_) s += fmt::format("bag: {} ({:.1f} MB)\n", p, static_cast<double>(fs::file_size(p)) / 1e6);
    return s;
  }

  std::vector<MessageRef> Index(const std::string& topic) override {
    std::vector<MessageRef> out;
    for (size_t b = 0; b < bags_.size(); ++b) {
      size_t i = 0;
      try {
        rosbag::View view(*bags_[b], rosbag::TopicQuery(topic));
        for (const rosbag::MessageInstance& m : view) {
          out.push_back(MessageRef{b, i, 0, instances_.size()});
          instances_.push_back(m);
          ++i;
        }
      } catch (const rosbag::BagException& e) {
        throw InputError(paths_[b], fmt::format("topic {} message {}", topic, i), "",
                         std::string("cannot read the message (truncated or corrupt bag?): ") + e.what());
      }
    }
    return out;
  }

  std::vector<uint8_t> Raw(const MessageRef& r, const std::string& topic) const override {
    try {
      return RawBytes(instances_[r.slot]);
    } catch (const std::exception& e) {
      throw InputError(path(r), Where(r, topic), "", std::string("cannot read the message (truncated or corrupt bag?): ") + e.what());
    }
  }

 private:
  std::vector<std::string> paths_;
  std::vector<std::unique_ptr<rosbag::Bag>> bags_;
  std::map<std::string, TopicStat> stats_;
  std::vector<rosbag::MessageInstance> instances_;
};

}  // namespace

std::unique_ptr<Recording> OpenRos1Bags(const std::vector<std::string>& paths) { return std::make_unique<Ros1Recording>(paths); }

}  // namespace lidvel::io
