// MCAP reader and writer (io/mcap.hpp), against the specification at https://mcap.dev/spec.
#include "io/mcap.hpp"

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>

#include "common/error.hpp"

namespace lidvel::io::mcap {

namespace {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B, kSummaryOffset = 0x0E, kDataEnd = 0x0F
};
// A chunk larger than this uncompressed is refused rather than allocated (a corrupt size field).
constexpr uint64_t kMaxChunkBytes = uint64_t{1} << 32;
constexpr const char* kTruncated = " (a recording cut short? `mcap recover` rewrites what is whole)";

// Little-endian fields of one record's content; a field past its end is an InputError.
class Cursor {
 public:
  Cursor(const uint8_t* p, uint64_t n, const std::string& file, std::string where) : p_(p), n_(n), file_(file), where_(std::move(where)) {}
  template <class T>
  T Get(const char* field) {
    Need(sizeof(T), field);
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string String(const char* field) {
    const uint32_t len = Get<uint32_t>(field);
    Need(len, field);
    std::string s(reinterpret_cast<const char*>(p_ + pos_), len);
    pos_ += len;
    return s;
  }
  std::map<std::string, std::string> StringMap(const char* field) {
    const uint32_t len = Get<uint32_t>(field);
    Need(len, field);
    Cursor inner(p_ + pos_, len, file_, where_);
    pos_ += len;
    std::map<std::string, std::string> m;
    while (inner.left() > 0) {
      std::string k = inner.String(field);
      m[k] = inner.String(field);
    }
    return m;
  }
  uint64_t pos() const { return pos_; }
  uint64_t left() const { return n_ - pos_; }
  void Need(uint64_t k, const char* field) const {
    if (n_ - pos_ < k)
      throw InputError(file_, where_, field, fmt::format("{} bytes needed, {} left in the record (corrupt or truncated)", k, n_ - pos_));
  }

 private:
  const uint8_t* p_;
  uint64_t n_, pos_ = 0;
  const std::string& file_;
  std::string where_;
};

}  // namespace

uint32_t Crc32(uint32_t crc, const uint8_t* p, size_t n) {
  while (n > 0) {   // zlib's length is a uInt
    const uInt k = static_cast<uInt>(std::min<size_t>(n, 1u << 30));
    crc = static_cast<uint32_t>(crc32(crc, p, k));
    p += k;
    n -= k;
  }
  return crc;
}

// ------------------------------------------------------------------------------------------ read

Reader::Reader(std::string path) : path_(std::move(path)) {
  in_.open(path_, std::ios::binary);
  if (!in_) throw InputError(path_, "", "", "cannot open");
  size_ = std::filesystem::file_size(path_);
  Scan();
}

std::vector<uint8_t> Reader::ReadAt(uint64_t offset, uint64_t n, const std::string& what) const {
  if (offset > size_ || n > size_ - offset)
    throw InputError(path_, what, "", fmt::format("{} bytes at byte {} run past the end of the file ({} bytes){}", n, offset, size_, kTruncated));
  std::vector<uint8_t> b(n);
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(offset));
  in_.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(n));
  if (static_cast<uint64_t>(in_.gcount()) != n) throw InputError(path_, what, "", "read failed");
  return b;
}

void Reader::Scan() {
  if (size_ < 8 || ReadAt(0, 8, "magic") != std::vector<uint8_t>(kMagic, kMagic + 8))
    throw InputError(path_, "", "magic", "not an MCAP file (no \\x89MCAP0 magic at the start)");
  uint32_t crc = Crc32(0, kMagic, 8);
  bool data_end = false;
  for (uint64_t at = 8; at < size_ && !data_end;) {
    const std::string where = fmt::format("record at byte {}", at);
    if (size_ - at < 9) throw InputError(path_, where, "length", std::string("the file ends inside a record's opcode and length") + kTruncated);
    const std::vector<uint8_t> head = ReadAt(at, 9, where);
    uint64_t len;
    std::memcpy(&len, head.data() + 1, 8);
    if (len > size_ - at - 9)
      throw InputError(path_, where, "length", fmt::format("{} bytes: beyond the end of the file{}", len, kTruncated));
    const uint8_t op = head[0];
    if (op == 0) throw InputError(path_, where, "opcode", "0 is not a record opcode (corrupt file)");
    if (op == kDataEnd) {
      const std::vector<uint8_t> body = ReadAt(at + 9, len, where);
      Cursor c(body.data(), body.size(), path_, where);
      const uint32_t want = c.Get<uint32_t>("data_section_crc");
      if (want != 0 && want != crc)
        throw InputError(path_, where, "data_section_crc", fmt::format("CRC32 {:08x} but the data section's bytes give {:08x} (corrupt file)", want, crc));
      data_end = true;
      break;
    }
    const std::vector<uint8_t> body = ReadAt(at + 9, len, where);
    crc = Crc32(Crc32(crc, head.data(), 9), body.data(), body.size());
    if (op == kFooter) throw InputError(path_, where, "", "a footer before the Data End record (corrupt file)");
    if (op == kChunk) {
      Cursor c(body.data(), body.size(), path_, where);
      c.Get<uint64_t>("message_start_time");
      c.Get<uint64_t>("message_end_time");
      ChunkRef ch;
      ch.uncompressed = c.Get<uint64_t>("uncompressed_size");
      ch.crc = c.Get<uint32_t>("uncompressed_crc");
      ch.compression = c.String("compression");
      ch.compressed = c.Get<uint64_t>("records");
      c.Need(ch.compressed, "records");
      ch.start = at + 9 + c.pos();
      chunks_.push_back(ch);
      const std::vector<uint8_t> records = Decompress(ch, where);
      ScanRecords(records.data(), records.size(), static_cast<int64_t>(chunks_.size() - 1), where + " (chunk)");
    } else {
      ReadRecord(op, body.data(), body.size(), -1, at + 9, where);
    }
    at += 9 + len;
  }
  if (!data_end) throw InputError(path_, "", "", std::string("no Data End record: the file ends in its data section") + kTruncated);
  if (size_ < 8 + 29 || ReadAt(size_ - 8, 8, "trailing magic") != std::vector<uint8_t>(kMagic, kMagic + 8))
    throw InputError(path_, "", "magic", std::string("no closing magic: the file ends before its footer") + kTruncated);
  const std::vector<uint8_t> footer = ReadAt(size_ - 8 - 29, 29, "footer");
  Cursor f(footer.data() + 9, 20, path_, "footer");
  const uint64_t summary_start = f.Get<uint64_t>("summary_start");
  f.Get<uint64_t>("summary_offset_start");
  const uint32_t summary_crc = f.Get<uint32_t>("summary_crc");
  if (footer[0] != kFooter) throw InputError(path_, "footer", "opcode", "the last record before the closing magic is not a footer");
  if (summary_crc != 0 && summary_start != 0) {
    if (summary_start > size_ - 8 - 4) throw InputError(path_, "footer", "summary_start", "beyond the footer");
    const std::vector<uint8_t> s = ReadAt(summary_start, size_ - 8 - 4 - summary_start, "summary");
    if (Crc32(0, s.data(), s.size()) != summary_crc) throw InputError(path_, "footer", "summary_crc", "the summary section's CRC32 does not match (corrupt file)");
  }
  for (size_t i = 0; i < messages_.size(); ++i)
    if (!channels_.count(messages_[i].channel))
      throw InputError(path_, fmt::format("message {}", i), "channel_id", fmt::format("channel {} has no Channel record", messages_[i].channel));
}

// A chunk's uncompressed records (n bytes at p), one by one.
void Reader::ScanRecords(const uint8_t* p, uint64_t n, int64_t chunk, const std::string& where) {
  for (uint64_t at = 0; at < n;) {
    const std::string w = fmt::format("{}, inner record at byte {}", where, at);
    if (n - at < 9) throw InputError(path_, w, "length", "a record's opcode and length run past the chunk");
    uint64_t len;
    std::memcpy(&len, p + at + 1, 8);
    if (len > n - at - 9) throw InputError(path_, w, "length", fmt::format("{} bytes: beyond the end of the chunk", len));
    ReadRecord(p[at], p + at + 9, len, chunk, at + 9, w);
    at += 9 + len;
  }
}

// One record's content (len bytes at p): in the data section (chunk < 0; offset: the content's
// file offset) or in chunk `chunk` (offset: within its uncompressed records).
void Reader::ReadRecord(uint8_t op, const uint8_t* p, uint64_t len, int64_t chunk, uint64_t offset, const std::string& w) {
  Cursor c(p, len, path_, w);
  if (op == kHeader) {
    profile_ = c.String("profile");
  } else if (op == kSchema) {
    Schema s;
    s.id = c.Get<uint16_t>("schema.id");
    s.name = c.String("schema.name");
    s.encoding = c.String("schema.encoding");
    s.data = c.String("schema.data");
    if (s.id == 0) throw InputError(path_, w, "schema.id", "0 is reserved (no schema)");
    schemas_[s.id] = s;
  } else if (op == kChannel) {
    Channel ch;
    ch.id = c.Get<uint16_t>("channel.id");
    ch.schema_id = c.Get<uint16_t>("channel.schema_id");
    ch.topic = c.String("channel.topic");
    ch.message_encoding = c.String("channel.message_encoding");
    ch.metadata = c.StringMap("channel.metadata");
    if (ch.schema_id != 0 && !schemas_.count(ch.schema_id))
      throw InputError(path_, w, "channel.schema_id", fmt::format("schema {} of topic {} has no Schema record before it", ch.schema_id, ch.topic));
    channels_[ch.id] = ch;
  } else if (op == kMessage) {
    MessageLocation m;
    m.channel = c.Get<uint16_t>("message.channel_id");
    c.Get<uint32_t>("message.sequence");
    m.log_time = c.Get<uint64_t>("message.log_time");
    c.Get<uint64_t>("message.publish_time");
    m.chunk = chunk;
    m.offset = offset + c.pos();
    m.length = c.left();
    messages_.push_back(m);
  } else if (chunk >= 0 && (op == kChunk || op == kChunkIndex || op == kFooter || op == kDataEnd)) {
    throw InputError(path_, w, "opcode", fmt::format("record 0x{:02x} inside a chunk", op));
  }
}

std::vector<uint8_t> Reader::Decompress(const ChunkRef& c, const std::string& where) const {
  if (c.uncompressed > kMaxChunkBytes) throw InputError(path_, where, "uncompressed_size", fmt::format("{} bytes: not a plausible chunk", c.uncompressed));
  const std::vector<uint8_t> src = ReadAt(c.start, c.compressed, where);
  std::vector<uint8_t> out;
  if (c.compression.empty()) {
    out = src;
  } else if ((c.compression == "zstd" || c.compression == "lz4") && c.uncompressed == 0) {
    // A chunk without records: its (non-empty) compressed frame holds nothing to read.
  } else if (c.compression == "zstd" || c.compression == "lz4") {
    // Streamed into a buffer that grows with what the data actually yields (up to the declared
    // size): a corrupt uncompressed_size does not allocate its gigabytes (fuzz/fuzz_mcap).
    const bool zstd = c.compression == "zstd";
    ZSTD_DCtx* z = zstd ? ZSTD_createDCtx() : nullptr;
    LZ4F_dctx* l = nullptr;
    if (!zstd && LZ4F_isError(LZ4F_createDecompressionContext(&l, LZ4F_VERSION))) l = nullptr;
    std::string error = zstd && !z ? "zstd: no decompression context" : "";
    size_t in_at = 0, out_at = 0;
    out.resize(static_cast<size_t>(std::min<uint64_t>(c.uncompressed, 1 << 20)));
    for (bool done = false; !done && error.empty();) {
      if (out_at == out.size()) {
        if (out.size() >= c.uncompressed) {
          if (in_at < src.size()) error = "more data than uncompressed_size";
          break;
        }
        out.resize(static_cast<size_t>(std::min<uint64_t>(c.uncompressed, 2 * out.size())));
      }
      size_t before_in = in_at, before_out = out_at, r = 0;
      if (zstd) {
        ZSTD_inBuffer in{src.data(), src.size(), in_at};
        ZSTD_outBuffer o{out.data(), out.size(), out_at};
        r = ZSTD_decompressStream(z, &o, &in);
        if (ZSTD_isError(r)) error = std::string("zstd: ") + ZSTD_getErrorName(r);
        in_at = in.pos, out_at = o.pos;
      } else if (l) {
        size_t in_n = src.size() - in_at, out_n = out.size() - out_at;
        r = LZ4F_decompress(l, out.data() + out_at, &out_n, src.data() + in_at, &in_n, nullptr);
        if (LZ4F_isError(r)) error = std::string("lz4: ") + LZ4F_getErrorName(r);
        in_at += in_n, out_at += out_n;
      } else {
        error = "lz4: no decompression context";
      }
      done = (r == 0 && in_at == src.size()) || (in_at == before_in && out_at == before_out && out_at < out.size());
    }
    if (z) ZSTD_freeDCtx(z);
    if (l) LZ4F_freeDecompressionContext(l);
    if (!error.empty()) throw InputError(path_, where, "records", error);
    out.resize(out_at);
  } else {
    throw InputError(path_, where, "compression", "'" + c.compression + "' is not a known chunk compression (zstd, lz4, or none)");
  }
  if (out.size() != c.uncompressed)
    throw InputError(path_, where, "uncompressed_size", fmt::format("{} bytes declared, {} decompressed (corrupt chunk)", c.uncompressed, out.size()));
  if (c.crc != 0 && Crc32(0, out.data(), out.size()) != c.crc)
    throw InputError(path_, where, "uncompressed_crc", "the chunk's CRC32 does not match its records (corrupt chunk)");
  return out;
}

std::vector<uint8_t> Reader::Data(const MessageLocation& m) const {
  if (m.chunk < 0) return ReadAt(m.offset, m.length, "message");
  if (cached_chunk_ != m.chunk) {
    cached_ = Decompress(chunks_[static_cast<size_t>(m.chunk)], fmt::format("chunk at byte {}", chunks_[static_cast<size_t>(m.chunk)].start));
    cached_chunk_ = m.chunk;
  }
  return std::vector<uint8_t>(cached_.begin() + static_cast<long>(m.offset), cached_.begin() + static_cast<long>(m.offset + m.length));
}

// ----------------------------------------------------------------------------------------- write

namespace {

class Builder {
 public:
  template <class T>
  Builder& Put(T v) {
    const size_t at = b.size();
    b.resize(at + sizeof(T));
    std::memcpy(b.data() + at, &v, sizeof(T));
    return *this;
  }
  Builder& Str(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Builder& Raw(const uint8_t* p, size_t n) {
    b.insert(b.end(), p, p + n);
    return *this;
  }
  // The record <op><length><content>.
  std::vector<uint8_t> Record(uint8_t op) const {
    Builder r;
    r.Put<uint8_t>(op).Put<uint64_t>(b.size()).Raw(b.data(), b.size());
    return r.b;
  }
  std::vector<uint8_t> b;
};

}  // namespace

struct Writer::Impl {
  std::ofstream out;
  std::string compression;
  size_t chunk_bytes = 0;
  uint64_t pos = 0;
  uint32_t crc = 0;
  bool closed = false;
  std::vector<std::vector<uint8_t>> schemas, channels;   // their records, for the summary
  std::vector<uint8_t> chunk;                            // the open chunk's records
  uint64_t chunk_start = UINT64_MAX, chunk_end = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index;   // channel → (log_time, offset)
  std::vector<std::vector<uint8_t>> chunk_indexes;
  std::map<uint16_t, uint64_t> counts;
  uint64_t messages = 0, first = UINT64_MAX, last = 0;

  void Emit(const std::vector<uint8_t>& b) {
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
    crc = Crc32(crc, b.data(), b.size());
    pos += b.size();
  }
  std::vector<uint8_t> Compress(const std::vector<uint8_t>& in) const {
    std::vector<uint8_t> o;
    if (compression == "zstd") {
      o.resize(ZSTD_compressBound(in.size()));
      const size_t r = ZSTD_compress(o.data(), o.size(), in.data(), in.size(), 3);
      if (ZSTD_isError(r)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(r));
      o.resize(r);
    } else if (compression == "lz4") {
      o.resize(LZ4F_compressFrameBound(in.size(), nullptr));
      const size_t r = LZ4F_compressFrame(o.data(), o.size(), in.data(), in.size(), nullptr);
      if (LZ4F_isError(r)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(r));
      o.resize(r);
    } else {
      o = in;
    }
    return o;
  }
  void FlushChunk() {
    if (chunk.empty()) return;
    const uint64_t start = pos;
    const std::vector<uint8_t> data = Compress(chunk);
    Builder c;
    c.Put<uint64_t>(chunk_start == UINT64_MAX ? 0 : chunk_start).Put<uint64_t>(chunk_end).Put<uint64_t>(chunk.size());
    c.Put<uint32_t>(Crc32(0, chunk.data(), chunk.size())).Str(compression).Put<uint64_t>(data.size()).Raw(data.data(), data.size());
    Emit(c.Record(kChunk));
    const uint64_t chunk_length = pos - start;
    Builder offsets;
    const uint64_t index_start = pos;
    for (const auto& [ch, entries] : chunk_index) {
      offsets.Put<uint16_t>(ch).Put<uint64_t>(pos);
      Builder m;
      m.Put<uint16_t>(ch).Put<uint32_t>(static_cast<uint32_t>(entries.size() * 16));
      for (const auto& [t, off] : entries) m.Put<uint64_t>(t).Put<uint64_t>(off);
      Emit(m.Record(kMessageIndex));
    }
    Builder ci;
    ci.Put<uint64_t>(chunk_start == UINT64_MAX ? 0 : chunk_start).Put<uint64_t>(chunk_end).Put<uint64_t>(start).Put<uint64_t>(chunk_length);
    ci.Put<uint32_t>(static_cast<uint32_t>(offsets.b.size())).Raw(offsets.b.data(), offsets.b.size());
    ci.Put<uint64_t>(pos - index_start).Str(compression).Put<uint64_t>(data.size()).Put<uint64_t>(chunk.size());
    chunk_indexes.push_back(ci.Record(kChunkIndex));
    chunk.clear();
    chunk_index.clear();
    chunk_start = UINT64_MAX;
    chunk_end = 0;
  }
};

Writer::Writer(const std::string& path, const std::string& profile, const std::string& compression, size_t chunk_bytes)
    : impl_(std::make_unique<Impl>()) {
  if (compression != "" && compression != "zstd" && compression != "lz4")
    throw std::invalid_argument("MCAP compression '" + compression + "' (zstd, lz4, or empty)");
  impl_->out.open(path, std::ios::binary | std::ios::trunc);
  if (!impl_->out) throw std::runtime_error("cannot write " + path);
  impl_->compression = compression;
  impl_->chunk_bytes = chunk_bytes;
  impl_->Emit(std::vector<uint8_t>(kMagic, kMagic + 8));
  Builder h;
  h.Str(profile).Str(std::string("lidvel ") + LIDVEL_VERSION);
  impl_->Emit(h.Record(kHeader));
}

Writer::~Writer() = default;

uint16_t Writer::AddSchema(const std::string& name, const std::string& encoding, const std::string& data) {
  const uint16_t id = static_cast<uint16_t>(impl_->schemas.size() + 1);
  Builder s;
  s.Put<uint16_t>(id).Str(name).Str(encoding).Str(data);
  impl_->schemas.push_back(s.Record(kSchema));
  impl_->chunk.insert(impl_->chunk.end(), impl_->schemas.back().begin(), impl_->schemas.back().end());
  return id;
}

uint16_t Writer::AddChannel(uint16_t schema, const std::string& topic, const std::string& encoding,
                            const std::map<std::string, std::string>& metadata) {
  const uint16_t id = static_cast<uint16_t>(impl_->channels.size());
  Builder m;
  for (const auto& [k, v] : metadata) m.Str(k).Str(v);
  Builder c;
  c.Put<uint16_t>(id).Put<uint16_t>(schema).Str(topic).Str(encoding).Put<uint32_t>(static_cast<uint32_t>(m.b.size())).Raw(m.b.data(), m.b.size());
  impl_->channels.push_back(c.Record(kChannel));
  impl_->chunk.insert(impl_->chunk.end(), impl_->channels.back().begin(), impl_->channels.back().end());
  return id;
}

void Writer::Write(uint16_t channel, uint64_t log_time, uint64_t publish_time, const std::vector<uint8_t>& data) {
  Impl& w = *impl_;
  Builder m;
  m.Put<uint16_t>(channel).Put<uint32_t>(static_cast<uint32_t>(w.counts[channel])).Put<uint64_t>(log_time).Put<uint64_t>(publish_time);
  m.Raw(data.data(), data.size());
  w.chunk_index[channel].emplace_back(log_time, w.chunk.size());
  const std::vector<uint8_t> rec = m.Record(kMessage);
  w.chunk.insert(w.chunk.end(), rec.begin(), rec.end());
  w.chunk_start = std::min(w.chunk_start, log_time);
  w.chunk_end = std::max(w.chunk_end, log_time);
  ++w.counts[channel];
  ++w.messages;
  w.first = std::min(w.first, log_time);
  w.last = std::max(w.last, log_time);
  if (w.chunk.size() >= w.chunk_bytes) w.FlushChunk();
}

void Writer::Close() {
  Impl& w = *impl_;
  if (w.closed) return;
  w.closed = true;
  w.FlushChunk();
  Builder end;
  end.Put<uint32_t>(w.crc);
  w.Emit(end.Record(kDataEnd));
  const uint64_t summary_start = w.pos;
  w.crc = 0;   // from here: the summary's CRC
  std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> groups;
  auto group = [&](uint8_t op, const std::vector<std::vector<uint8_t>>& records) {
    if (records.empty()) return;
    const uint64_t start = w.pos;
    for (const auto& r : records) w.Emit(r);
    groups.emplace_back(op, start, w.pos - start);
  };
  group(kSchema, w.schemas);
  group(kChannel, w.channels);
  Builder st;
  st.Put<uint64_t>(w.messages).Put<uint16_t>(static_cast<uint16_t>(w.schemas.size())).Put<uint32_t>(static_cast<uint32_t>(w.channels.size()));
  st.Put<uint32_t>(0).Put<uint32_t>(0).Put<uint32_t>(static_cast<uint32_t>(w.chunk_indexes.size()));
  st.Put<uint64_t>(w.messages ? w.first : 0).Put<uint64_t>(w.messages ? w.last : 0);
  Builder counts;
  for (const auto& [ch, n] : w.counts) counts.Put<uint16_t>(ch).Put<uint64_t>(n);
  st.Put<uint32_t>(static_cast<uint32_t>(counts.b.size())).Raw(counts.b.data(), counts.b.size());
  group(kStatistics, {st.Record(kStatistics)});
  group(kChunkIndex, w.chunk_indexes);
  const uint64_t offsets_start = w.pos;
  for (const auto& [op, start, len] : groups) {
    Builder o;
    o.Put<uint8_t>(op).Put<uint64_t>(start).Put<uint64_t>(len);
    w.Emit(o.Record(kSummaryOffset));
  }
  Builder f;
  f.Put<uint8_t>(kFooter).Put<uint64_t>(20).Put<uint64_t>(summary_start).Put<uint64_t>(offsets_start);
  w.Emit(f.b);
  Builder tail;
  tail.Put<uint32_t>(w.crc).Raw(kMagic, 8);
  w.Emit(tail.b);
  w.out.close();
  if (!w.out) throw std::runtime_error("writing the MCAP file failed (disk full?)");
}

}  // namespace lidvel::io::mcap
