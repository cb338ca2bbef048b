// libFuzzer target: the scenario reader (SPEC §6) on arbitrary text, including its cost bound.
#include "common/error.hpp"
#include "io/scenario_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    lidvel::io::ParseScenario(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
