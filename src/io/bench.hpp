#pragma once
// `lidvel bench`: time per pipeline stage on a dataset (the paper's Table IV), and the
// closed-form lidar solver against the Ceres formulation of the same cost, measured in one run.
#include <filesystem>
#include <string>

namespace lidvel::io {

// dataset empty: simulate the embedded demo drive into `work`. Returns the printed report.
std::string RunBench(const std::filesystem::path& dataset, const std::filesystem::path& work, bool progress);

}  // namespace lidvel::io
