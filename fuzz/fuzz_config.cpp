// libFuzzer target: the options file of `run --config` on arbitrary text, through the reader the
// CLI uses (io::LoadOptionsFile); every failure must be an InputError naming the file.
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/options_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = lidvel::fuzz::WriteScratch("config.yaml", data, size);
  lidvel::pipeline::PipelineOptions o;
  try {
    lidvel::io::LoadOptionsFile(o, path);
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
