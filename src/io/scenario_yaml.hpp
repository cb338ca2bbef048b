#pragma once
#include <string>

#include "sim/scenario.hpp"

namespace lidvel::io {

// Parses a scenario (SPEC §6). Unknown keys, wrong types and out-of-range values are
// InputErrors naming the file and the key path.
sim::Scenario LoadScenario(const std::string& path);
sim::Scenario ParseScenario(const std::string& yaml_text, const std::string& name_for_errors);

// What simulating a scenario costs, estimated from its values before any work: the dataset's size
// on disk and the time on one core. Both readers refuse a scenario above kMaxDatasetBytes or
// kMaxSimulateSeconds with these figures in the message, so that a typo (an 8192² camera for
// 600 s at 50 Hz) fails at once instead of filling the disk for days.
struct SimulationCost {
  double frames = 0, lidar_points = 0, camera_pixels = 0;
  double bytes = 0, seconds = 0;
};
SimulationCost EstimateSimulationCost(const sim::Scenario& s);
// A 600 s drive (the longest duration_s) with the demo's camera at 10 Hz: ≈ 12 GB, ≈ 1.8 h.
inline constexpr double kMaxDatasetBytes = 50e9;
inline constexpr double kMaxSimulateSeconds = 3 * 3600;

}  // namespace lidvel::io

namespace lidvel::io {
// The scenario as YAML that ParseScenario reads back to the same values.
std::string ScenarioToYaml(const sim::Scenario& s);
}  // namespace lidvel::io
