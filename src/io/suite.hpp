#pragma once
// `lidvel suite` and `lidvel demo`: simulate scenarios, run every method, evaluate, and write
// the paper-style report.
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/options.hpp"
#include "sim/scenario.hpp"

namespace lidvel::io {

struct SuiteSettings {
  // (method, detector) of every run; each scenario is run once per entry.
  std::vector<std::pair<std::string, std::string>> runs = {{"none", "oracle"}, {"centroid", "oracle"}, {"held", "oracle"}, {"lidar", "oracle"},
                                                              {"fusion", "oracle"}};
  bool overwrite = false;
  bool progress = true;
  std::string kind = "suite";       // the output marker's kind: --overwrite replaces only the same kind
  std::vector<std::filesystem::path> inputs;   // never replaced by the output (the scenario directory, the config)
  pipeline::PipelineOptions base;   // options shared by every run (--config)
};

// Scenarios of NAME (an embedded one, "library" for the library but the demo — scenarios/*.yaml and
// scenarios/turning/ —, "rotating" for the HDL-64 set of scenarios/rotating/, "turning" for
// scenarios/turning/ alone) or of a directory of YAMLs.
std::vector<sim::Scenario> ResolveSuite(const std::string& name_or_dir);
// The embedded scenario NAME only, whatever directories the working directory holds.
sim::Scenario EmbeddedScenario(const std::string& name);
// Writes OUT/{datasets,runs}/, OUT/metrics.json, OUT/records.csv, OUT/report.md; returns the report text.
std::string RunSuite(const std::vector<sim::Scenario>& scenarios, const std::filesystem::path& out, const SuiteSettings& s);

}  // namespace lidvel::io
