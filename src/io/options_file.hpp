#pragma once
// The `--config` file of `run` and `suite`, with every failure an InputError naming the file:
// io::LoadOptionsYaml refuses keys that are not plain names itself; this wrapper also turns any
// yaml-cpp error left (`{}: 1` was one, found by fuzz/fuzz_config.cpp) into one naming the file.
#include <string>

#include "pipeline/options.hpp"

namespace lidvel::io {

void LoadOptionsFile(pipeline::PipelineOptions& options, const std::string& path);

}  // namespace lidvel::io
