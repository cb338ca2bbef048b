// libFuzzer target: dataset.yaml's reader (mounts, camera, rates) on arbitrary text.
#include "common/error.hpp"
#include "io/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const YAML::Exception&) {
    return 0;   // yaml-cpp's own syntax errors: LoadYamlFile turns them into InputErrors
  }
  try {
    lidvel::io::ReadDatasetInfo(root, "dataset.yaml");
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
