// The options: every one declared with a range, every out-of-range value refused with its key
// named, and docs/options.md generated from the same declarations.
#include <gtest/gtest.h>

#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "common/error.hpp"
#include "io/options_yaml.hpp"
#include "pipeline/options.hpp"
#include "test_util.hpp"

using namespace lidvel;
using Kind = pipeline::OptionRef::Kind;

namespace {

// The dotted name as nested YAML: a.b.c: v → a: {b: {c: v}}.
std::string NestedYaml(const std::string& name, const std::string& value) {
  std::string yaml, indent;
  size_t start = 0;
  for (size_t dot = name.find('.'); dot != std::string::npos; dot = name.find('.', start)) {
    yaml += indent + name.substr(start, dot - start) + ":\n";
    indent += "  ";
    start = dot + 1;
  }
  return yaml + indent + name.substr(start) + ": " + value + "\n";
}

// Values that lie outside the option's range: just below (or at an open bound), above, and not finite.
std::vector<std::string> OutOfRange(const pipeline::OptionRef& r) {
  std::vector<std::string> v = {".nan", ".inf", "-.inf", fmt::format("{}", r.max + std::max(1.0, std::abs(r.max)))};
  v.push_back(fmt::format("{}", r.min_open ? r.min : r.min - std::max(1.0, std::abs(r.min))));
  return v;
}

}  // namespace

TEST(Options, EveryDefaultLiesInItsDeclaredRange) {
  pipeline::PipelineOptions o;
  const auto options = pipeline::ListOptions(o);
  EXPECT_GT(options.size(), 140u);
  for (const auto& r : options) {
    EXPECT_FALSE(r.header.empty()) << r.name;
    if (r.kind != Kind::kNumber && r.kind != Kind::kInteger) continue;
    EXPECT_TRUE(std::isfinite(r.min) && std::isfinite(r.max)) << r.name << ": every number has finite bounds";
    EXPECT_LT(r.min, r.max) << r.name;
  }
  EXPECT_NO_THROW(pipeline::ValidateOptions(o));
}

TEST(Options, EveryOutOfRangeValueInAConfigIsAnErrorNamingTheKey) {
  test::TempDir tmp("options_range");
  pipeline::PipelineOptions defaults;
  int cases = 0;
  for (const auto& r : pipeline::ListOptions(defaults)) {
    std::vector<std::string> bad;
    if (r.kind == Kind::kNumber || r.kind == Kind::kInteger) bad = OutOfRange(r);
    if (r.kind == Kind::kChoice) bad = {"no_such_choice"};
    if (r.kind == Kind::kInteger) bad.push_back(fmt::format("{}", r.min + 0.5));
    for (const std::string& value : bad) {
      const auto path = tmp / "config.yaml";
      test::WriteText(path, NestedYaml(r.name, value));
      pipeline::PipelineOptions o;
      try {
        io::LoadOptionsYaml(o, path.string());
        ADD_FAILURE() << r.name << ": " << value << " was accepted";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(r.name), std::string::npos) << e.what();
      }
      ++cases;
    }
  }
  EXPECT_GT(cases, 500);
}

TEST(Options, ValidationOfOptionsSetInCodeNamesTheOption) {
  // The case: a zero prior σ with a zero box σ ran and wrote ±5 m/s vertical velocities.
  pipeline::PipelineOptions o;
  o.lidar.prior_sigma_mps = 0;
  try {
    pipeline::ValidateOptions(o);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lidar.prior_sigma_mps"), std::string::npos) << e.what();
  }
  pipeline::PipelineOptions p;
  p.tracker.kalman.box_center_sigma_m = 0;
  EXPECT_THROW(pipeline::ValidateOptions(p), std::invalid_argument);
  pipeline::PipelineOptions q;
  q.lidar.passes = 1000000;   // would run for hours
  EXPECT_THROW(pipeline::ValidateOptions(q), std::invalid_argument);
  pipeline::PipelineOptions c;
  c.camera_ego.min_depth_m = 90;   // above max_depth_m
  EXPECT_THROW(pipeline::ValidateOptions(c), std::invalid_argument);
}

TEST(Options, InRangeValuesAreTakenExactly) {
  test::TempDir tmp("options_ok");
  test::WriteText(tmp / "c.yaml", "lidar: {voxel_size_m: 0.4, passes: 3, cost: variance}\ntracker: {kalman: {accel_sigma_mps2: 2}}\n");
  pipeline::PipelineOptions o;
  io::LoadOptionsYaml(o, (tmp / "c.yaml").string());
  EXPECT_EQ(o.lidar.voxel_size_m, 0.4);
  EXPECT_EQ(o.lidar.passes, 3);
  EXPECT_EQ(o.lidar.cost, velocity::Cost::kVariance);
  EXPECT_EQ(o.tracker.kalman.accel_sigma_mps2, 2.0);
  test::WriteText(tmp / "u.yaml", "lidar: {voxel_size: 0.4}\n");
  EXPECT_THROW(io::LoadOptionsYaml(o, (tmp / "u.yaml").string()), InputError);
  test::WriteText(tmp / "l.yaml", "lidar: {voxel_size_m: [0.4, 0.5]}\n");
  EXPECT_THROW(io::LoadOptionsYaml(o, (tmp / "l.yaml").string()), InputError);
}

TEST(Options, TheReferenceInDocsIsGeneratedFromTheDeclarations) {
  const std::string doc = test::ReadText(test::SourceDir() + "/docs/options.md");
  EXPECT_EQ(doc, pipeline::OptionsMarkdown()) << "regenerate it: build/lidvel options > docs/options.md";
}
