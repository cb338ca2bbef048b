#include "io/options_file.hpp"

#include <fmt/format.h>
#include <stdexcept>
#include <yaml-cpp/yaml.h>

#include "common/error.hpp"
#include "io/options_yaml.hpp"

namespace lidvel::io {

void LoadOptionsFile(pipeline::PipelineOptions& options, const std::string& path) {
  try {
    LoadOptionsYaml(options, path);
  } catch (const YAML::Exception& e) {
    const std::string where = e.mark.is_null() ? "" : fmt::format("line {}, column {}", e.mark.line + 1, e.mark.column + 1);
    throw InputError(path, where, "", "not an options file (every key must be a plain option name): " + e.msg);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, "", "", e.what());
  }
}

}  // namespace lidvel::io
