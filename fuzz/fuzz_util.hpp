#pragma once
// Shared by the fuzz targets: the readers under test take paths, so each input is written to one
// per-process file in RAM (/dev/shm when present) and read back. An InputError is the expected,
// clean outcome of a bad input; anything else escaping a reader (a crash, a sanitizer report, a
// foreign exception) is a finding.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "common/error.hpp"

namespace lidvel::fuzz {

inline std::filesystem::path Scratch(const std::string& name) {
  const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  const std::filesystem::path dir = base / ("lidvel_fuzz_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

inline std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::filesystem::path p = Scratch(name);
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p.string();
}

// A recording (ROS 1 bag, ROS 2 MCAP) opened as `run` opens it, then every frame decoded with its
// image; the InputErrors of bad input caught, frame by frame as `run` skips them.
template <class Open>
void ReadEveryFrame(Open open) {
  try {
    const auto src = open();
    for (size_t k = 0; k < src->size(); ++k) {
      try {
        src->Load(k, true);
      } catch (const lidvel::InputError&) {
      }
    }
  } catch (const lidvel::InputError&) {
  }
}

}  // namespace lidvel::fuzz
