// libFuzzer target: the PCD reader on arbitrary bytes.
#include "common/error.hpp"
#include "io/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto cols = lidvel::io::ParsePcd(std::string(reinterpret_cast<const char*>(data), size), "fuzz.pcd");
    // Every column holds one value a point, whatever the header said.
    for (const auto& c : cols)
      if (c.values.size() != cols.front().values.size()) __builtin_trap();
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
