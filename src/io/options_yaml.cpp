#include "io/options_yaml.hpp"

#include <algorithm>
#include <functional>
#include <map>
#include <stdexcept>

#include "common/error.hpp"
#include "io/yaml_util.hpp"

namespace lidvel::io {

void LoadOptionsYaml(pipeline::PipelineOptions& o, const std::string& path) {
  using Kind = pipeline::OptionRef::Kind;
  const YAML::Node root = LoadYamlFile(path);
  auto opts = pipeline::ListOptions(o);
  std::map<std::string, const pipeline::OptionRef*> by_name;
  for (const pipeline::OptionRef& r : opts) by_name[r.name] = &r;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& prefix) {
    if (!n.IsMap()) throw InputError(path, "", prefix.empty() ? "<root>" : prefix, "expected a mapping");
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) throw InputError(path, "", prefix.empty() ? "<root>" : prefix, "a key that is not a plain option name");
      const std::string key = Join(prefix, kv.first.as<std::string>());
      if (kv.second.IsMap()) {
        walk(kv.second, key);
        continue;
      }
      const auto it = by_name.find(key);
      if (it == by_name.end()) throw InputError(path, "", key, "unknown option");
      const pipeline::OptionRef& r = *it->second;
      try {
        if (!kv.second.IsScalar()) throw InputError(path, "", key, "expected a single value");
        if (r.kind == Kind::kChoice || r.kind == Kind::kText) r.set_text(kv.second.as<std::string>());
        else r.SetChecked(kv.second.as<double>());
      } catch (const YAML::Exception&) {
        throw InputError(path, "", key, "expected a number");
      } catch (const std::invalid_argument& e) {
        throw InputError(path, "", key, e.what());
      }
    }
  };
  walk(root, "");
  try {
    pipeline::ValidateOptions(o);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, "", "", e.what());
  }
}

pipeline::PipelineOptions OptionsFromRunJson(const nlohmann::json& run, const std::string& path) {
  using Kind = pipeline::OptionRef::Kind;
  pipeline::PipelineOptions o;
  if (!run.contains("options") || !run["options"].is_object()) throw InputError(path, "", "options", "missing");
  const nlohmann::json& j = run["options"];
  for (const pipeline::OptionRef& r : pipeline::ListOptions(o)) {
    std::string ptr = "/" + r.name;
    std::replace(ptr.begin(), ptr.end(), '.', '/');
    const nlohmann::json::json_pointer p(ptr);
    if (!j.contains(p)) continue;
    const nlohmann::json& v = j[p];
    try {
      if (r.kind == Kind::kChoice || r.kind == Kind::kText) {
        if (!v.is_string()) throw std::invalid_argument("expected text");
        r.set_text(v.get<std::string>());
      } else {
        if (!v.is_number()) throw std::invalid_argument("expected a number");
        r.SetChecked(v.get<double>());
      }
    } catch (const std::invalid_argument& e) {
      throw InputError(path, "", "options." + r.name, e.what());
    }
  }
  return o;
}

}  // namespace lidvel::io
