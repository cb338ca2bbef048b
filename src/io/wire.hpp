#pragma once
// The bytes of one serialized ROS message, in either of the two wire formats lidvel reads:
//
// - ROS 1 (roscpp serialization): little-endian, packed, no alignment; time = uint32 sec, uint32
//   nsec; std_msgs/Header starts with uint32 seq.
// - ROS 2 (OMG CDR, XCDR1 as Fast-CDR writes it): a 4-byte encapsulation header {0x00, 0x01} (CDR,
//   little-endian; {0x00, 0x00} is big-endian) + 2 option bytes, then the fields in order, each
//   primitive aligned to its own size (1, 2, 4, 8) counted from the end of that header; a string
//   is uint32 length (with its terminating NUL) then the bytes; a sequence is uint32 count then
//   the elements; a fixed array only its elements; time = int32 sec, uint32 nanosec; the header
//   has no seq.
//
// Apart from the header and time, every message lidvel reads has the same field order in both,
// so one decoder per message (io/ros_messages.cpp) serves ROS 1 bags and ROS 2 recordings.
#include <cstdint>
#include <cstring>
#include <fmt/format.h>
#include <string>
#include <vector>

namespace lidvel::io {

// A failure inside one message: the field at fault; the caller adds file, topic and index.
struct MessageError {
  std::string field, what;
};

enum class Wire { kRos1, kCdr };

struct MsgHeader {
  int64_t stamp_ns = 0;   // since the Unix epoch
  std::string frame_id;
};

class WireReader {
 public:
  WireReader(const uint8_t* data, size_t size, Wire wire) : p_(data), size_(size), wire_(wire) {
    if (wire_ != Wire::kCdr) return;
    if (size_ < 4) throw MessageError{"encapsulation", fmt::format("{} bytes: no CDR encapsulation header", size_)};
    if (p_[0] != 0x00 || p_[1] > 0x01)
      throw MessageError{"encapsulation", fmt::format("CDR representation {:02x} {:02x} is not plain CDR (00 01)", p_[0], p_[1])};
    if (p_[1] == 0x00) throw MessageError{"encapsulation", "big-endian CDR is not supported"};
    origin_ = pos_ = 4;
  }
  explicit WireReader(const std::vector<uint8_t>& b, Wire wire) : WireReader(b.data(), b.size(), wire) {}

  template <class T>
  T Get(const char* field) {
    Align(sizeof(T));
    Need(sizeof(T), field);
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  bool Bool(const char* field) { return Get<uint8_t>(field) != 0; }
  std::string String(const char* field) {
    uint32_t n = Get<uint32_t>(field);
    Need(n, field);
    const char* s = reinterpret_cast<const char*>(p_ + pos_);
    pos_ += n;
    if (wire_ == Wire::kCdr && n > 0) {
      if (s[n - 1] != '\0') throw MessageError{field, "CDR string without its terminating NUL"};
      --n;
    }
    return std::string(s, n);
  }
  // A sequence's element count, checked against the bytes left (each element at least `min_bytes`).
  uint32_t Count(const char* field, size_t min_bytes) {
    const uint32_t n = Get<uint32_t>(field);
    if (min_bytes > 0 && static_cast<uint64_t>(n) * min_bytes > left())
      throw MessageError{field, fmt::format("{} elements of at least {} bytes claimed, {} bytes left (truncated or corrupt)", n,
                                            min_bytes, left())};
    return n;
  }
  // n raw bytes (uint8[] data): a pointer into the message.
  const uint8_t* Take(size_t n, const char* field) {
    Need(n, field);
    const uint8_t* q = p_ + pos_;
    pos_ += n;
    return q;
  }
  std::vector<uint8_t> Blob(const char* field) {
    const uint32_t n = Count(field, 1);
    const uint8_t* q = Take(n, field);
    return std::vector<uint8_t>(q, q + n);
  }
  int64_t Time(const char* field) {
    const int64_t sec = wire_ == Wire::kCdr ? static_cast<int64_t>(Get<int32_t>(field)) : static_cast<int64_t>(Get<uint32_t>(field));
    const uint32_t nsec = Get<uint32_t>(field);
    if (nsec >= 1000000000u) throw MessageError{field, fmt::format("nanoseconds {} ≥ 10⁹", nsec)};
    return sec * 1000000000 + nsec;
  }
  MsgHeader Header() {
    MsgHeader h;
    if (wire_ == Wire::kRos1) Get<uint32_t>("header.seq");
    h.stamp_ns = Time("header.stamp");
    h.frame_id = String("header.frame_id");
    return h;
  }
  void Align(size_t a) {
    if (wire_ != Wire::kCdr || a <= 1) return;
    const size_t rel = pos_ - origin_;
    const size_t pad = (a - rel % a) % a;
    Need(pad, "alignment");
    pos_ += pad;
  }
  size_t left() const { return size_ - pos_; }
  size_t position() const { return pos_; }
  Wire wire() const { return wire_; }

 private:
  void Need(size_t n, const char* field) const {
    if (size_ - pos_ < n)
      throw MessageError{field, fmt::format("message ends at byte {} where {} more bytes were expected (truncated)", size_, n)};
  }
  const uint8_t* p_;
  size_t size_ = 0, pos_ = 0, origin_ = 0;
  Wire wire_;
};

// CDR (little-endian) serialization, for the messages lidvel writes into MCAP.
class CdrWriter {
 public:
  CdrWriter() : b_{0x00, 0x01, 0x00, 0x00} {}
  template <class T>
  void Put(T v) {
    Align(sizeof(T));
    const size_t at = b_.size();
    b_.resize(at + sizeof(T));
    std::memcpy(b_.data() + at, &v, sizeof(T));
  }
  void Bool(bool v) { Put<uint8_t>(v ? 1 : 0); }
  void String(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    b_.insert(b_.end(), s.begin(), s.end());
    b_.push_back(0);
  }
  void Blob(const uint8_t* data, size_t n) {
    Put<uint32_t>(static_cast<uint32_t>(n));
    b_.insert(b_.end(), data, data + n);
  }
  void Time(int64_t ns) {   // floor division: a negative time keeps nanosec in [0, 10⁹)
    int64_t sec = ns / 1000000000, nsec = ns % 1000000000;
    if (nsec < 0) --sec, nsec += 1000000000;
    Put<int32_t>(static_cast<int32_t>(sec));
    Put<uint32_t>(static_cast<uint32_t>(nsec));
  }
  void Header(int64_t stamp_ns, const std::string& frame_id) {
    Time(stamp_ns);
    String(frame_id);
  }
  std::vector<uint8_t>& bytes() { return b_; }

 private:
  void Align(size_t a) {
    const size_t rel = b_.size() - 4;
    b_.resize(b_.size() + (a - rel % a) % a, 0);
  }
  std::vector<uint8_t> b_;
};

}  // namespace lidvel::io
