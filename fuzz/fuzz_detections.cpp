// libFuzzer target: the published layout's detection files, 3D and 2D (SPEC §8), on arbitrary
// text; the first byte picks which.
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/detections_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string path = lidvel::fuzz::WriteScratch("000001.yaml", data + 1, size - 1);
  try {
    if (data[0] % 2 == 0) lidvel::io::ReadDetection3dYaml(path);
    else lidvel::io::ReadDetection2dYaml(path);
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
