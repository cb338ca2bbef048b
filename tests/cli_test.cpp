// The command line as a user meets it: exit codes, messages that name the file and field, no
// half-written output.
#include <gtest/gtest.h>

#include <cstdlib>

#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {

struct Result {
  int code;
  std::string output;
};

Result Lidvel(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(LIDVEL_BINARY) + " -q " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return {WEXITSTATUS(rc), lidvel::test::ReadText(log)};
}

}  // namespace

TEST(Cli, BadScenarioNamesFileAndKeyAndWritesNothing) {
  lidvel::test::TempDir tmp("cli");
  lidvel::test::WriteText(tmp / "bad.yaml", "name: x\nlidar: {model: livox_horizon, range_noise: 0.02}\n");
  const Result r = Lidvel("simulate " + (tmp / "bad.yaml").string() + " -o " + (tmp / "out").string(), tmp / "log");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("bad.yaml"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("lidar.range_noise"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(tmp / "out"));
  EXPECT_FALSE(fs::exists(tmp / "out.partial"));
}

TEST(Cli, MissingDatasetAndUnknownOptionAreErrors) {
  lidvel::test::TempDir tmp("cli2");
  Result r = Lidvel("run " + (tmp / "nope").string() + " -o " + (tmp / "out").string(), tmp / "log");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("nope"), std::string::npos) << r.output;
  r = Lidvel("run x -o y --method magic", tmp / "log");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("magic"), std::string::npos) << r.output;
}

TEST(Cli, SimulateRunEvalRoundTrip) {
  lidvel::test::TempDir tmp("cli3");
  lidvel::test::WriteText(tmp / "s.yaml",
                          "name: cli\nseed: 1\nduration_s: 0.6\n"
                          "camera: {width: 380, height: 142, fx: 242, fy: 241, cx: 203, cy: 72, noise_std: 2.0}\nobjects:\n"
                          "  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, 2, 0], yaw_deg: 180}, speed_mps: 6}\n");
  ASSERT_EQ(Lidvel("simulate " + (tmp / "s.yaml").string() + " -o " + (tmp / "ds").string(), tmp / "log").code, 0);
  ASSERT_EQ(Lidvel("run " + (tmp / "ds").string() + " -o " + (tmp / "run").string(), tmp / "log").code, 0);
  // The run refuses to overwrite without --overwrite.
  EXPECT_NE(Lidvel("run " + (tmp / "ds").string() + " -o " + (tmp / "run").string(), tmp / "log").code, 0);
  const Result e = Lidvel("eval " + (tmp / "ds").string() + " " + (tmp / "run").string(), tmp / "log");
  EXPECT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("lidar"), std::string::npos);
  EXPECT_TRUE(fs::exists(tmp / "run" / "metrics.json"));
  // A config with an unknown option names it.
  lidvel::test::WriteText(tmp / "c.yaml", "lidar: {voxel_sise_m: 0.3}\n");
  const Result c = Lidvel("run " + (tmp / "ds").string() + " -o " + (tmp / "run2").string() + " --config " + (tmp / "c.yaml").string(), tmp / "log");
  EXPECT_NE(c.code, 0);
  EXPECT_NE(c.output.find("lidar.voxel_sise_m"), std::string::npos) << c.output;
  // The onnx detector without a model, or with a missing one: the error names the option or file.
  const std::string onnx_run = "run " + (tmp / "ds").string() + " -o " + (tmp / "run3").string() + " --detector onnx";
  Result o = Lidvel(onnx_run, tmp / "log");
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.output.find("onnx.model"), std::string::npos) << o.output;
  o = Lidvel(onnx_run + " --onnx-model " + (tmp / "yolo.onnx").string(), tmp / "log");
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.output.find("yolo.onnx"), std::string::npos) << o.output;
  EXPECT_FALSE(fs::exists(tmp / "run3"));
  EXPECT_FALSE(fs::exists(tmp / "run3.partial"));
}
