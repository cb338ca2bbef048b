// Every input a fuzz target (fuzz/) found a problem with, replayed through the same reader: the
// outcome must be a value or an InputError, nothing else. Files in tests/data/fuzz_regressions/
// are named by their target: config_*, pcd_*, csv_*, scenario_*, dataset_*, detections_*, kitti_*, mcap_*
// (csv_, detections_ and kitti_ keep the fuzz input's first byte, which picks the reader).
#include <gtest/gtest.h>

#include <filesystem>

#include "common/error.hpp"
#include "io/csv.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/frame_source.hpp"
#include "io/kitti_raw.hpp"
#include "io/published_layout.hpp"
#include "io/options_file.hpp"
#include "io/pcd.hpp"
#include "io/run_output.hpp"
#include "io/scenario_yaml.hpp"
#include "test_util.hpp"

using namespace lidvel;
namespace fs = std::filesystem;

namespace {

void Replay(const fs::path& file, const fs::path& scratch) {
  const std::string name = file.filename().string();
  const std::string bytes = test::ReadText(file);
  auto rest = [&](const std::string& as) {
    const fs::path p = scratch / as;
    test::WriteText(p, bytes.substr(bytes.empty() ? 0 : 1));
    return p.string();
  };
  if (name.starts_with("config_")) {
    pipeline::PipelineOptions o;
    test::WriteText(scratch / "c.yaml", bytes);
    io::LoadOptionsFile(o, (scratch / "c.yaml").string());
  } else if (name.starts_with("pcd_")) {
    io::ParsePcd(bytes, name);
  } else if (name.starts_with("scenario_")) {
    io::ParseScenario(bytes, name);
  } else if (name.starts_with("dataset_")) {
    io::ReadDatasetInfo(YAML::Load(bytes), name);
  } else if (name.starts_with("csv_") && !bytes.empty()) {
    const std::string p = rest("f.csv");
    if (bytes[0] % 4 == 0) io::ReadPosesCsv(p);
    else if (bytes[0] % 4 == 1) io::ReadObjectsCsv(p);
    else if (bytes[0] % 4 == 2) io::ReadTracksCsv(p);
  } else if (name.starts_with("detections_") && !bytes.empty()) {
    const std::string p = rest("000001.yaml");
    if (bytes[0] % 2 == 0) io::ReadDetection3dYaml(p);
    else io::ReadDetection2dYaml(p);
  } else if (name.starts_with("kitti_") && !bytes.empty()) {
    const std::string text = bytes.substr(1);
    int64_t ns = 0;
    switch (static_cast<unsigned char>(bytes[0]) % 5) {
      case 0: io::ParseKittiTime(text, &ns); break;
      case 1: io::ParseOxts(text, name); break;
      case 2: io::ParseKittiTrackingLabels(text, name, Iso3::Identity()); break;
      case 3: io::KittiCalib(rest("calib.txt")).RigidRT("R", "T"); break;
      default: EXPECT_FALSE(io::ParseNameTime(text, &ns) && ns < 0) << name;
    }
  } else if (name.starts_with("mcap_")) {
    // fuzz/fuzz_mcap: the ROS 2 reader on the file, the lidar as either topic of the seeds.
    for (const char* lidar : {"/livox/lidar", "/points"}) {
      io::BagOptions o;
      o.lidar_topic = lidar;
      try {
        const auto src = io::OpenBags({file.string()}, o);
        for (size_t k = 0; k < src->size(); ++k) src->Load(k, true);
      } catch (const InputError&) {
      }
    }
  } else {
    ADD_FAILURE() << name << ": no reader for this prefix";
  }
}

}  // namespace

TEST(FuzzRegressions, EveryFindingGivesAnInputErrorOrAValue) {
  test::TempDir tmp("fuzzreg");
  int n = 0;
  for (const auto& e : fs::directory_iterator(test::SourceDir() + "/tests/data/fuzz_regressions")) {
    ++n;
    try {
      Replay(e.path(), tmp.path());
    } catch (const InputError&) {
    } catch (const YAML::Exception&) {
      // yaml-cpp's syntax errors before a reader sees the text (dataset_: the fuzz target feeds
      // YAML::Load itself; LoadYamlFile turns these into InputErrors for files).
      EXPECT_TRUE(e.path().filename().string().starts_with("dataset_")) << e.path();
    } catch (const std::exception& x) {
      ADD_FAILURE() << e.path() << ": " << x.what();
    }
  }
  EXPECT_GT(n, 0);
}
