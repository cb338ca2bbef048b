#pragma once
// The `--config` file of `run` and `suite`, with every failure an InputError naming the file:
// pipeline::LoadOptionsYaml lets yaml-cpp's own conversion errors through for keys that are not
// plain names (`{}: 1`, found by fuzz/fuzz_config.cpp), which would reach the user as a bare
// "bad conversion".
#include <string>

#include "pipeline/options.hpp"

namespace lidvel::io {

void LoadOptionsFile(pipeline::PipelineOptions& options, const std::string& path);

}  // namespace lidvel::io
