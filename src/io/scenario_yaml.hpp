#pragma once
#include <string>

#include "sim/scenario.hpp"

namespace lidvel::io {

// Parses a scenario (SPEC §6). Unknown keys, wrong types and out-of-range values are
// InputErrors naming the file and the key path.
sim::Scenario LoadScenario(const std::string& path);
sim::Scenario ParseScenario(const std::string& yaml_text, const std::string& name_for_errors);

}  // namespace lidvel::io

namespace lidvel::io {
// The scenario as YAML that ParseScenario reads back to the same values.
std::string ScenarioToYaml(const sim::Scenario& s);
}  // namespace lidvel::io
