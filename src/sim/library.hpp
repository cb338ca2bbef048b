#pragma once
// The scenario library of the repository (scenarios/*.yaml), and the rotating-lidar set
// (scenarios/rotating/*.yaml, named rotating/NAME), compiled in.
#include <string>
#include <utility>
#include <vector>

namespace lidvel::sim {

const std::vector<std::pair<std::string, std::string>>& EmbeddedScenarios();

}  // namespace lidvel::sim
