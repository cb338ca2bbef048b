#pragma once
// MCAP files (https://mcap.dev/spec, format version "0"), read and written here: Debian has no MCAP
// library. A file is the magic "\x89MCAP0\r\n", records <opcode u8><length u64><content>, and the
// magic again. All integers little-endian; a String is u32 length + bytes, a Map u32 byte length +
// entries. The records used (opcodes): Header 0x01, Footer 0x02, Schema 0x03, Channel 0x04,
// Message 0x05, Chunk 0x06 (records compressed as a whole: "", "zstd" or "lz4" frames, with a
// CRC32 of the uncompressed bytes), Message Index 0x07, Chunk Index 0x08, Statistics 0x0B,
// Summary Offset 0x0E, Data End 0x0F (CRC32 of every byte before it). Others are skipped.
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace lidvel::io::mcap {

struct Schema {
  uint16_t id = 0;
  std::string name, encoding, data;
};
struct Channel {
  uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};
// Where a message's data lies: in the file (chunk < 0) or in chunk `chunk`'s uncompressed records.
struct MessageLocation {
  uint16_t channel = 0;
  uint64_t log_time = 0;
  int64_t chunk = -1;
  uint64_t offset = 0, length = 0;
};

// Reads the data section from start to Data End, record by record (the summary, when there is one,
// is only checked, not relied on). A file without Data End, footer and closing magic — a recorder
// killed before it closed the file — is an error saying so (`mcap recover` rewrites its whole
// chunks). Every length is checked against the bytes there and every CRC that is not 0; errors
// are InputErrors naming the file and the byte where the record starts.
class Reader {
 public:
  explicit Reader(std::string path);
  const std::string& path() const { return path_; }
  const std::map<uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<uint16_t, Channel>& channels() const { return channels_; }
  const std::vector<MessageLocation>& messages() const { return messages_; }   // in file order
  std::string profile() const { return profile_; }
  // One message's data (the last chunk read is kept decompressed: messages are read in order).
  std::vector<uint8_t> Data(const MessageLocation& m) const;

 private:
  struct ChunkRef {
    uint64_t start = 0;   // file offset of the chunk's records field
    uint64_t compressed = 0, uncompressed = 0;
    uint32_t crc = 0;
    std::string compression;
  };
  void Scan();
  void ScanRecords(const uint8_t* p, uint64_t n, int64_t chunk, const std::string& where);
  void ReadRecord(uint8_t op, const uint8_t* p, uint64_t len, int64_t chunk, uint64_t offset, const std::string& where);
  std::vector<uint8_t> ReadAt(uint64_t offset, uint64_t n, const std::string& what) const;
  std::vector<uint8_t> Decompress(const ChunkRef& c, const std::string& where) const;

  std::string path_;
  mutable std::ifstream in_;
  uint64_t size_ = 0;
  std::string profile_;
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::vector<MessageLocation> messages_;
  std::vector<ChunkRef> chunks_;
  mutable int64_t cached_chunk_ = -1;
  mutable std::vector<uint8_t> cached_;
};

// Writes a chunked, indexed MCAP: messages go into chunks of about chunk_bytes (compressed with
// "zstd", "lz4" or ""), each followed by its message indexes; Close() writes Data End with the
// data section's CRC, the summary (schemas, channels, statistics, chunk indexes), the summary
// offsets and the footer with the summary's CRC.
class Writer {
 public:
  Writer(const std::string& path, const std::string& profile, const std::string& compression, size_t chunk_bytes = 4 << 20);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema, const std::string& topic, const std::string& encoding,
                      const std::map<std::string, std::string>& metadata = {});
  void Write(uint16_t channel, uint64_t log_time, uint64_t publish_time, const std::vector<uint8_t>& data);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// CRC-32 (ISO-HDLC, zlib's) of n bytes, continuing from crc.
uint32_t Crc32(uint32_t crc, const uint8_t* p, size_t n);

}  // namespace lidvel::io::mcap
