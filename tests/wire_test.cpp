// The wire formats and the MCAP container against hand-solved bytes (io/wire.hpp, io/mcap.hpp):
// CDR alignment relative to the payload after the encapsulation header, strings with their NUL,
// the Livox point stride CDR pads to, ROS 1's packed header; CRC-32's check value; a minimal MCAP
// file built by hand (with an empty compressed chunk); and the writer read back through every
// compression.
#include <gtest/gtest.h>

#include <cstring>
#include <zstd.h>

#include "common/error.hpp"
#include "io/mcap.hpp"
#include "io/ros_messages.hpp"
#include "io/wire.hpp"
#include "test_util.hpp"

using namespace lidvel;
using namespace lidvel::io;

namespace {

template <class T>
void Append(std::vector<uint8_t>& b, T v) {
  const size_t at = b.size();
  b.resize(at + sizeof(T));
  std::memcpy(b.data() + at, &v, sizeof(T));
}

TEST(Cdr, PrimitivesAreAlignedToTheirSizeFromThePayloadStart) {
  // struct {uint8 a; uint32 b; uint8 c; float64 d; string s}: a at 0, 3 pad, b at 4, c at 8, 7 pad,
  // d at 16, s's length at 24 ("ab" + NUL = 3), its bytes at 28 — offsets after the 4-byte header.
  std::vector<uint8_t> want = {0x00, 0x01, 0x00, 0x00, 7, 0, 0, 0};
  Append<uint32_t>(want, 0xdeadbeef);
  want.push_back(9);
  want.insert(want.end(), 7, 0);
  Append<double>(want, -2.5);
  Append<uint32_t>(want, 3);
  want.insert(want.end(), {'a', 'b', 0});
  CdrWriter w;
  w.Put<uint8_t>(7);
  w.Put<uint32_t>(0xdeadbeef);
  w.Put<uint8_t>(9);
  w.Put<double>(-2.5);
  w.String("ab");
  EXPECT_EQ(w.bytes(), want);
  WireReader r(want, Wire::kCdr);
  EXPECT_EQ(r.Get<uint8_t>("a"), 7);
  EXPECT_EQ(r.Get<uint32_t>("b"), 0xdeadbeef);
  EXPECT_EQ(r.Get<uint8_t>("c"), 9);
  EXPECT_EQ(r.Get<double>("d"), -2.5);
  EXPECT_EQ(r.String("s"), "ab");
  EXPECT_EQ(r.left(), 0u);
}

TEST(Cdr, ARos1HeaderHasSeqAndUnsignedSecondsACdrHeaderNeither) {
  std::vector<uint8_t> ros1;
  Append<uint32_t>(ros1, 41);            // seq
  Append<uint32_t>(ros1, 1700000000);    // sec
  Append<uint32_t>(ros1, 123456789);     // nsec
  Append<uint32_t>(ros1, 4);
  ros1.insert(ros1.end(), {'m', 'a', 'p', '1'});
  WireReader a(ros1, Wire::kRos1);
  const MsgHeader h1 = a.Header();
  EXPECT_EQ(h1.stamp_ns, 1700000000123456789LL);
  EXPECT_EQ(h1.frame_id, "map1");
  CdrWriter w;
  w.Header(1700000000123456789LL, "map1");
  std::vector<uint8_t> cdr = {0x00, 0x01, 0x00, 0x00};
  Append<int32_t>(cdr, 1700000000);
  Append<uint32_t>(cdr, 123456789);
  Append<uint32_t>(cdr, 5);
  cdr.insert(cdr.end(), {'m', 'a', 'p', '1', 0});
  EXPECT_EQ(w.bytes(), cdr);
  WireReader b(cdr, Wire::kCdr);
  const MsgHeader h2 = b.Header();
  EXPECT_EQ(h2.stamp_ns, h1.stamp_ns);
  EXPECT_EQ(h2.frame_id, "map1");
  // Big-endian and XCDR2 encapsulations are refused by name.
  cdr[1] = 0x00;
  EXPECT_THROW(WireReader(cdr, Wire::kCdr), MessageError);
  cdr[1] = 0x07;
  EXPECT_THROW(WireReader(cdr, Wire::kCdr), MessageError);
}

TEST(Cdr, LivoxPointsAreNineteenBytesPaddedToTwentyBetweenPoints) {
  // Header (stamp 8, "f\0" 6 → 14), pad to 16, timebase u64 16..24, point_num 24, lidar_id 28,
  // rsvd 29..32, count 32, point 0 at 36 (offset_time, x y z, 3 bytes → 55), pad 1, point 1 at 56.
  std::vector<uint8_t> b = {0x00, 0x01, 0x00, 0x00};
  Append<int32_t>(b, 1700000000);
  Append<uint32_t>(b, 5);
  Append<uint32_t>(b, 2);
  b.insert(b.end(), {'f', 0, 0, 0});
  Append<uint64_t>(b, 1700000000000000005ULL);
  Append<uint32_t>(b, 2);
  b.insert(b.end(), {0, 0, 0, 0});
  Append<uint32_t>(b, 2);
  for (uint32_t i = 0; i < 2; ++i) {
    ASSERT_EQ(b.size() - 4, i == 0 ? 36u : 56u);
    Append<uint32_t>(b, 1000 * (i + 1));
    for (float c : {1.5f + i, -2.0f, 0.25f}) Append<float>(b, c);
    b.insert(b.end(), {static_cast<uint8_t>(10 + i), 0, static_cast<uint8_t>(3 + i)});
    if (i == 0) b.push_back(0);
  }
  WireReader r(b, Wire::kCdr);
  const LivoxMsg m = ReadLivox(r);
  EXPECT_EQ(m.timebase, 1700000000000000005ULL);
  ASSERT_EQ(m.points.size(), 2u);
  EXPECT_EQ(m.points[1].offset_time, 2000u);
  EXPECT_EQ(m.points[1].x, 2.5f);
  EXPECT_EQ(m.points[1].reflectivity, 11);
  EXPECT_EQ(m.points[1].line, 4);
}

TEST(Mcap, Crc32IsZlibsIsoHdlcCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(mcap::Crc32(0, reinterpret_cast<const uint8_t*>(s), 9), 0xCBF43926u);
}

TEST(Mcap, AHandBuiltMinimalFileHasNoMessagesAndAWrongDataCrcIsNamed) {
  // magic, Header("ros2", "x"), DataEnd(crc), Footer(0, 0, 0), magic.
  const uint8_t magic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  auto build = [&](bool right_crc, bool empty_chunk = false) {
    std::vector<uint8_t> f(magic, magic + 8);
    f.push_back(0x01);
    Append<uint64_t>(f, 4 + 4 + 4 + 1);
    Append<uint32_t>(f, 4);
    f.insert(f.end(), {'r', 'o', 's', '2'});
    Append<uint32_t>(f, 1);
    f.push_back('x');
    if (empty_chunk) {
      // A chunk without records, compressed: a zstd frame of nothing (not 0 bytes long).
      std::vector<uint8_t> z(ZSTD_compressBound(0));
      z.resize(ZSTD_compress(z.data(), z.size(), nullptr, 0, 3));
      f.push_back(0x06);
      Append<uint64_t>(f, 8 + 8 + 8 + 4 + 4 + 4 + 8 + z.size());
      Append<uint64_t>(f, 0);
      Append<uint64_t>(f, 0);
      Append<uint64_t>(f, 0);   // uncompressed_size
      Append<uint32_t>(f, 0);   // uncompressed_crc: none
      Append<uint32_t>(f, 4);
      f.insert(f.end(), {'z', 's', 't', 'd'});
      Append<uint64_t>(f, z.size());
      f.insert(f.end(), z.begin(), z.end());
    }
    const uint32_t crc = mcap::Crc32(0, f.data(), f.size());
    f.push_back(0x0F);
    Append<uint64_t>(f, 4);
    Append<uint32_t>(f, right_crc ? crc : crc ^ 1);
    f.push_back(0x02);
    Append<uint64_t>(f, 20);
    Append<uint64_t>(f, 0);
    Append<uint64_t>(f, 0);
    Append<uint32_t>(f, 0);
    f.insert(f.end(), magic, magic + 8);
    return std::string(f.begin(), f.end());
  };
  test::TempDir tmp("mcap_min");
  test::WriteText(tmp / "min.mcap", build(true));
  const mcap::Reader r((tmp / "min.mcap").string());
  EXPECT_EQ(r.profile(), "ros2");
  EXPECT_TRUE(r.messages().empty());
  test::WriteText(tmp / "empty_chunk.mcap", build(true, true));
  EXPECT_TRUE(mcap::Reader((tmp / "empty_chunk.mcap").string()).messages().empty());
  test::WriteText(tmp / "crc.mcap", build(false));
  try {
    mcap::Reader bad((tmp / "crc.mcap").string());
    FAIL() << "a wrong data section CRC was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("data_section_crc"), std::string::npos) << e.what();
  }
}

TEST(Mcap, WhatTheWriterWritesTheReaderReadsBackInEveryCompression) {
  test::TempDir tmp("mcap_rt");
  for (const char* compression : {"", "zstd", "lz4"}) {
    SCOPED_TRACE(compression);
    const std::string path = (tmp / (std::string("rt_") + compression + ".mcap")).string();
    {
      mcap::Writer w(path, "ros2", compression, 2000);   // small chunks: several of them
      const uint16_t s = w.AddSchema("std_msgs/msg/String", "ros2msg", "string data\n");
      const uint16_t a = w.AddChannel(s, "/a", "cdr", {{"k", "v"}});
      const uint16_t b = w.AddChannel(s, "/b", "cdr");
      for (uint64_t i = 0; i < 300; ++i) w.Write(i % 3 ? a : b, 1000 + i, 1000 + i, std::vector<uint8_t>(1 + i % 17, static_cast<uint8_t>(i)));
      w.Close();
    }
    const mcap::Reader r(path);
    ASSERT_EQ(r.messages().size(), 300u);
    ASSERT_EQ(r.channels().size(), 2u);
    EXPECT_EQ(r.channels().at(0).topic, "/a");
    EXPECT_EQ(r.channels().at(0).metadata.at("k"), "v");
    EXPECT_EQ(r.schemas().at(1).data, "string data\n");
    for (uint64_t i = 0; i < 300; ++i) {
      const mcap::MessageLocation& m = r.messages()[i];
      EXPECT_EQ(m.log_time, 1000 + i);
      EXPECT_EQ(r.channels().at(m.channel).topic, i % 3 ? "/a" : "/b");
      EXPECT_EQ(r.Data(m), std::vector<uint8_t>(1 + i % 17, static_cast<uint8_t>(i)));
    }
    EXPECT_GT(r.messages().back().chunk, 2);
  }
}

}  // namespace
