#pragma once
// What the recording tests share (tests/bag_test.cpp: ROS 1; tests/ros2_test.cpp: ROS 2): running
// lidvel and the Python/node writers, reading tracks.csv, comparing a recording's run with the
// dataset run it was written from, and the short simulated drive they all record.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace lidvel::test {

namespace fs = std::filesystem;

constexpr long kEpoch_s = 1700000000;   // write_bag.py's default --epoch

struct Result {
  int code;
  std::string output;
};

inline Result Shell(const std::string& cmd, const fs::path& log) {
  const int rc = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  return {WEXITSTATUS(rc), ReadText(log)};
}
inline Result Lidvel(const std::string& args, const fs::path& log) { return Shell(std::string(LIDVEL_BINARY) + " -q " + args, log); }
inline Result WriteBag(const fs::path& ds, const fs::path& bag, const std::string& args, const fs::path& log) {
  return Shell(std::string(LIDVEL_PYTHON) + " " + SourceDir() + "/tests/data/write_bag.py " + ds.string() + " " +
                   bag.string() + " " + args,
               log);
}

inline std::vector<std::vector<std::string>> CsvRows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(ReadText(p));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

// "1700000000.123456789" minus the epoch, from the text: the digits a double could not hold at 1.7e9.
inline double RelativeFromAbsolute(const std::string& t) {
  const size_t dot = t.find('.');
  return static_cast<double>(std::stol(t.substr(0, dot)) - kEpoch_s) + std::stod("0" + t.substr(dot));
}

// tracks.csv of a bag run against the dataset run's. The inputs are equal but for the point times'
// representation: the dataset's float32 seconds since t0 (half an ulp at 0.1 s: 3.7e-9 s) against
// the bag's integer ns (PointCloud2 layouts with absolute float64 times: 256 ns / 0.24 µs steps).
// At ≤ 15 m/s that moves a point by ≤ 4 µm, far below the simulated range noise (2 cm); but the
// estimators make discrete choices (RANSAC and IRLS inliers, KLT features) that such a change
// can flip, and each flip moves an estimate within its own uncertainty. So: the same tracks in the
// same frames at the same times, positions within half the range noise (1 cm), each velocity axis
// within half its σ from the run's covariance (at least 2 mm/s, the printed digits' scale).
inline void ExpectSameTracks(const fs::path& ds_run, const fs::path& bag_run, double tol_m = 0.01, double sigma_fraction = 0.5) {
  const auto a = CsvRows(ds_run / "tracks.csv"), b = CsvRows(bag_run / "tracks.csv");
  ASSERT_EQ(a.size(), b.size()) << "different number of track rows";
  ASSERT_GT(a.size(), 5u) << "too few tracks to compare";
  ASSERT_EQ(a[0], b[0]);
  for (size_t i = 1; i < a.size(); ++i) {
    SCOPED_TRACE("row " + std::to_string(i));
    ASSERT_EQ(a[i].size(), b[i].size());
    EXPECT_EQ(a[i][0], b[i][0]);   // frame
    EXPECT_EQ(a[i][2], b[i][2]);   // track_id
    EXPECT_EQ(a[i][3], b[i][3]);   // class
    // t: absolute with nanosecond digits, the dataset's time plus the epoch.
    EXPECT_EQ(b[i][1].size(), std::string("1700000000.000000000").size()) << b[i][1];
    EXPECT_NEAR(RelativeFromAbsolute(b[i][1]), std::stod(a[i][1]), 1e-9) << b[i][1] << " vs " << a[i][1];
    for (int c : {4, 5, 6}) EXPECT_NEAR(std::stod(a[i][c]), std::stod(b[i][c]), tol_m) << a[0][c];
    const int var_column[3] = {14, 17, 19};   // cxx, cyy, czz
    for (int k = 0; k < 3; ++k) {
      const double tol_mps = std::max(2e-3, sigma_fraction * std::sqrt(std::stod(a[i][var_column[k]])));
      EXPECT_NEAR(std::stod(a[i][11 + k]), std::stod(b[i][11 + k]), tol_mps) << a[0][11 + k];
    }
  }
}

// One short simulated drive (a crossing car and an oncoming one, static clutter, a small camera)
// and its dataset run, shared by a suite's tests: RecordingDrive::SetUp("tag") in SetUpTestSuite.
class RecordingDrive {
 public:
  explicit RecordingDrive(const std::string& tag) : tmp_(tag) {
    WriteText(tmp_ / "s.yaml",
              "name: bagdrive\nseed: 5\nduration_s: 1.5\nframe_rate_hz: 10\n"
              "camera: {width: 480, height: 180, fx: 306, fy: 305, cx: 257, cy: 91, noise_std: 2.0,\n"
              "         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}\n"
              "ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 6}\n"
              "objects:\n"
              "  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [22, -9, 0], yaw_deg: 90}, speed_mps: 8}\n"
              "  - {id: 2, class: car, size: [4.6, 1.85, 1.5], start: {xyz: [40, 3.6, 0], yaw_deg: 180}, speed_mps: 9}\n"
              "static: {random_boxes: 10, area: [-10, 60, -30, 30]}\n");
    ok_ = Lidvel("simulate " + (tmp_ / "s.yaml").string() + " -o " + ds().string(), tmp_ / "log").code == 0 &&
          Lidvel("run " + ds().string() + " -o " + ds_run().string() + " " + kRunArgs, tmp_ / "log").code == 0;
  }
  bool ok() const { return ok_; }
  fs::path ds() const { return tmp_ / "ds"; }
  fs::path ds_run() const { return tmp_ / "ds_run"; }
  fs::path operator/(const std::string& s) const { return tmp_ / s; }
  // Fusion exercises the camera path; the cluster detector needs no ground truth (a bag has none).
  static constexpr const char* kRunArgs = "--method fusion --detector cluster";

 private:
  TempDir tmp_;
  bool ok_ = false;
};

// A test suite over one RecordingDrive (Tag::kName names its temp directory): the drive is
// simulated and run once for all the suite's tests.
template <class Tag>
class DriveTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    drive_ = new RecordingDrive(Tag::kName);
    ASSERT_TRUE(drive_->ok());
  }
  static void TearDownTestSuite() {
    delete drive_;
    drive_ = nullptr;
  }
  static fs::path ds() { return drive_->ds(); }
  static fs::path ds_run() { return drive_->ds_run(); }
  static fs::path tmp(const std::string& s) { return *drive_ / s; }
  static constexpr const char* kRunArgs = RecordingDrive::kRunArgs;
  static inline RecordingDrive* drive_ = nullptr;
};

}  // namespace lidvel::test
