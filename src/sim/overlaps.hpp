#pragma once
// Objects of a scenario that pass through each other. The simulator renders each body on its own
// path, so two whose boxes intersect mix their returns in a way no street does (a car driving
// through a truck); a scenario should keep them apart, and `lidvel simulate` (and `suite`) warns when it does not.
#include <string>
#include <vector>

#include "sim/scenario.hpp"

namespace lidvel::sim {

struct Overlap {
  int id_a = 0, id_b = 0;          // object ids, id_a < id_b
  double t_first = 0, t_last = 0;  // s, the first and last sampled times the boxes intersect (separate contacts in between are not told apart)
};

// Every pair of objects whose boxes intersect (footprint and height) at some time of the drive,
// sampled every step_s (at least 1 ms) from 0 to duration_s; pairs in the order of the scenario's objects.
std::vector<Overlap> Overlaps(const Scenario& s, double step_s = 0.01);

std::string Describe(const Overlap& o);

}  // namespace lidvel::sim
