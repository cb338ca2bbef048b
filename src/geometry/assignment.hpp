#pragma once
// Minimum-cost assignment (Kuhn–Munkres, O(n³)) of rows to columns of a rectangular cost matrix.
#include <Eigen/Core>
#include <vector>

namespace lidvel {

// result[r] = assigned column of row r, or -1. Entries >= `forbidden` are never assigned.
std::vector<int> Hungarian(const Eigen::MatrixXd& cost, double forbidden);

}  // namespace lidvel
