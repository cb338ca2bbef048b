// libFuzzer target: the options file of `run --config` on arbitrary text. Option values are
// checked by ValidateOptions (std::invalid_argument naming the option), run here too.
#include <stdexcept>

#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/options_yaml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidvel::fuzz::WriteScratch("config.yaml", data, size);
  lidvel::pipeline::PipelineOptions o;
  try {
    lidvel::io::LoadOptionsYaml(o, path);
    lidvel::pipeline::ValidateOptions(o);
  } catch (const lidvel::InputError&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
