#pragma once
// Pipeline options from files: a YAML config (`--config`: nested keys, e.g. lidar: {voxel_size_m:
// 0.4}) and the options block of a run's run.json.
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/options.hpp"

namespace lidvel::io {

// Applies the file's options on top of `options`. InputError naming the file and the key on an
// unknown key, a value of the wrong kind, or a value outside the option's declared range.
void LoadOptionsYaml(pipeline::PipelineOptions& options, const std::string& path);

// The options a run recorded in its run.json ("options", as OptionsJson writes them): every key
// present is applied and checked like a config file's (InputError naming `path` and the key);
// keys the file lacks (a run written before the option existed) keep their defaults.
pipeline::PipelineOptions OptionsFromRunJson(const nlohmann::json& run, const std::string& path);

}  // namespace lidvel::io
