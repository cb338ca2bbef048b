// The lidvel command line: simulate, run, info, eval, suite, demo, bench, options (SPEC §7).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "common/allocator.hpp"

#include "common/error.hpp"
#include "common/interrupt.hpp"
#include "io/bench.hpp"
#include "io/eval_run.hpp"
#include "io/files.hpp"
#include "io/frame_source.hpp"
#include "io/options_yaml.hpp"
#include "io/options_file.hpp"
#include "io/run_dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "io/suite.hpp"
#include "pipeline/options.hpp"
#include "io/generate.hpp"

using namespace lidvel;

namespace {

// `eval`: the runs scored against the dataset's truth; metrics.json, records.csv, the tables.
void EvalCommand(const std::string& eval_dataset, const std::vector<std::string>& eval_runs, const std::string& eval_json) {
  std::vector<io::RunEvaluation> evals;
  for (const std::string& r : eval_runs) {
    evals.push_back(io::EvaluateRun(eval_dataset, r));
    // No (object, frame) matched: a run of another dataset, or of nothing; an RMSE over n = 0 would read as perfect.
    if (evals.back().records.empty())
      throw InputError(r, "", "tracks", "no track of this run matches a ground-truth object of " + eval_dataset +
                                            " (n = 0): is it a run of this dataset?");
  }
  const std::string path = eval_json.empty() ? (std::filesystem::path(eval_runs.front()) / "metrics.json").string() : eval_json;
  // metrics.json and records.csv replace only files inside a lidvel output, never a user's own files.
  for (const std::filesystem::path& p : {std::filesystem::path(path), std::filesystem::path(path).parent_path() / "records.csv"})
    if (std::filesystem::exists(p) && io::OutputKind(std::filesystem::absolute(p).parent_path()).empty())
      throw InputError(p.string(), "", "output", "exists outside a lidvel output directory: refusing to replace it");
  io::WriteTextAtomic(path, io::MetricsJson(evals).dump(2) + "\n");
  io::WriteTextAtomic(std::filesystem::path(path).parent_path() / "records.csv", io::RecordsCsv(evals));
  std::printf("%s", io::MetricsTable(evals).c_str());
  std::printf("\nego-motion, relative pose error over 10 m segments (KITTI metric):\n%s", io::EgoTable(evals).c_str());
  std::printf("metrics written to %s\n", path.c_str());
}

struct SuiteArgs {
  std::string name, out, config, detector;
  bool overwrite = false;
};

// `suite` (args given) or `demo`: simulate, run every method, evaluate, print the headline table.
void SuiteCommand(const std::optional<SuiteArgs>& args, const std::string& demo_out, bool demo_overwrite, bool quiet) {
  io::SuiteSettings ss;
  ss.progress = !quiet;
  std::vector<sim::Scenario> scenarios;
  std::string out;
  if (args) {
    if (!args->config.empty()) io::LoadOptionsFile(ss.base, args->config);
    for (auto& r : ss.runs) r.second = args->detector;
    ss.overwrite = args->overwrite;
    ss.inputs = {args->config};
    if (std::filesystem::is_directory(args->name)) ss.inputs.push_back(args->name);
    scenarios = io::ResolveSuite(args->name);
    out = args->out;
  } else {
    ss.runs.push_back({"lidar", "cluster"});
    ss.overwrite = demo_overwrite;
    ss.kind = "demo";
    scenarios = {io::EmbeddedScenario("demo")};
    out = demo_out;
  }
  const std::string report = io::RunSuite(scenarios, out, ss);
  // The headline table: the first section of the report.
  const size_t a = report.find("## "), b = report.find("## ", a + 3);
  std::printf("%s", report.substr(a, b - a).c_str());
  std::printf("report: %s/report.md\nmetrics: %s/metrics.json\nper-record errors: %s/records.csv\n", out.c_str(),
              out.c_str(), out.c_str());
}

// The config first, then the explicit command-line choices on top.
void ApplyConfig(const std::string& config, const CLI::App& run, pipeline::PipelineOptions& options) {
  const pipeline::PipelineOptions given = options;
  io::LoadOptionsFile(options, config);
  if (run.count("--method") > 0) options.method = given.method;
  if (run.count("--detector") > 0) options.detector = given.detector;
  if (run.count("--detector-2d") > 0) options.detector_2d = given.detector_2d;
  if (run.count("--onnx-model") > 0) options.onnx.model = given.onnx.model;
}

// Bag inputs (docs/bags.md): the options `run` and `info` share.
void AddBagOptions(CLI::App* c, io::BagOptions& b) {
  c->add_option("--lidar-topic", b.lidar_topic, "lidar topic (default: the one CustomMsg / PointCloud2 topic)");
  c->add_option("--image-topic", b.image_topic, "image topic (default: the one Image / CompressedImage topic)");
  c->add_option("--camera-info-topic", b.camera_info_topic, "camera info topic (default: beside the image topic)");
  c->add_option("--pose-topic", b.pose_topic, "pose topic: Odometry, PoseStamped, or /tf (default: the one such topic; none: lidar odometry)");
  c->add_option("--imu-topic", b.imu_topic, "sensor_msgs/Imu topic for the odometry (default: the one such topic)");
  c->add_option("--world-frame", b.world_frame, "world frame of /tf poses")->capture_default_str();
  c->add_option("--base-frame", b.base_frame, "vehicle frame: poses' child, extrinsics' parent")->capture_default_str();
  c->add_option("--calib", b.calib, "YAML with T_B_L, T_B_C, camera, D supplying or overriding the bag's");
  c->add_option("--image-match", b.image_match_fraction, "an image matches the frame whose start is nearest, within this fraction of the period")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  c->add_option("--livox-tag-mask", b.livox_tag_mask, "Livox CustomMsg: drop points whose tag has any of these bits (0x0f: flagged noise)")
      ->check(CLI::Range(0u, 255u))->capture_default_str();
}

struct RunArgs {
  std::vector<std::string> inputs;
  std::string out, config, ego_source;
  pipeline::PipelineOptions options;
  io::RunSettings settings;
  bool no_result_bag = false;
};

CLI::App* AddRunCommand(CLI::App& app, RunArgs& a) {
  auto* run = app.add_subcommand("run", "run the pipeline on a dataset directory, ROS 1 bags, a ROS 2 recording or a KITTI raw drive");
  run->add_option("input", a.inputs,
                  "dataset directory (SPEC §6), one or more .bag files of one recording (any order), a rosbag2 directory, .mcap or "
                  ".db3 file (ROS 2), or a KITTI raw *_sync drive")
      ->required();
  run->add_option("-o,--output", a.out, "run output directory to write")->required();
  run->add_option("--config", a.config, "YAML file of options (see README; printed into run.json)");
  run->add_option("--method", a.options.method, "velocity method")->check(CLI::IsMember({"none", "centroid", "held", "lidar", "fusion"}));
  run->add_option("--detector", a.options.detector,
                  "3D detector (file: DATASET/detections/ and/or detections_2d/; onnx: 2D boxes from --onnx-model, 3D from their frustum)")
      ->check(CLI::IsMember({"oracle", "cluster", "file", "onnx"}));
  run->add_option("--detector-2d", a.options.detector_2d, "2D boxes joined to the 3D ones as camera ROIs")
      ->check(CLI::IsMember({"none", "file", "onnx"}));
  run->add_option("--onnx-model", a.options.onnx.model, "YOLO-style ONNX model (onnx.model)");
  run->add_option("--max-frames", a.settings.max_frames, "process only the first N frames")->check(CLI::NonNegativeNumber);
  run->add_option("--ego", a.ego_source, "ego-motion source (ego.source): the INS poses or the lidar odometry")
      ->check(CLI::IsMember({"ins", "odometry"}));
  run->add_flag("--strict", a.settings.strict, "stop at the first bad frame instead of skipping it");
  run->add_flag("--overwrite", a.settings.overwrite, "replace an existing output directory");
  AddBagOptions(run, a.settings.bag);
  run->add_flag("--no-result-bag", a.no_result_bag, "write no result recording (--output-format none)");
  run->add_option("--output-format", a.settings.result_format,
                  "result recording: auto (OUT/result.bag for ROS 1 bags, OUT/result.mcap for ROS 2 recordings, none otherwise), "
                  "bag, mcap or none, for any input")
      ->check(CLI::IsMember({"auto", "bag", "mcap", "none"}))->capture_default_str();
  run->add_option("--kitti-labels", a.settings.kitti.labels, "KITTI drive: tracking labels (label_02/NNNN.txt) for --detector file");
  return run;
}

// `run`: the config merged under the command line's options, the input through the pipeline.
void RunCommand(RunArgs& ra, const CLI::App& run, bool quiet) {
  if (!ra.config.empty()) ApplyConfig(ra.config, run, ra.options);
  if (!ra.ego_source.empty())
    ra.options.ego.source = ra.ego_source == "odometry" ? ego::EgoOptions::Source::kOdometry : ego::EgoOptions::Source::kIns;
  ra.settings.progress = !quiet;
  if (ra.no_result_bag) ra.settings.result_format = "none";
  const io::RunSummary s = io::RunInput(ra.inputs, ra.out, ra.options, ra.settings);
  std::printf("run written to %s: %d frames processed, %d skipped, %.1f ms per frame\n", ra.out.c_str(), s.frames_processed,
              s.frames_skipped, s.mean_frame_ms);
  if (s.frames_skipped > 0) std::printf("skipped frames and their errors are listed in %s/run.json\n", ra.out.c_str());
}

struct SimulateArgs {
  std::string scenario, out;
  bool overwrite = false, bag = false;
};

CLI::App* AddSimulateCommand(CLI::App& app, SimulateArgs& a) {
  auto* simulate = app.add_subcommand("simulate", "simulate a scenario YAML into a dataset directory");
  simulate->add_option("scenario", a.scenario, "scenario YAML (SPEC §6)")->required();
  simulate->add_option("-o,--output", a.out, "dataset directory to write")->required();
  simulate->add_flag("--overwrite", a.overwrite, "replace an existing output directory");
  simulate->add_flag("--bag", a.bag, "also write the drive as a Livox ROS 1 bag, DATASET/drive.bag");
  return simulate;
}

void SimulateCommand(const SimulateArgs& a, bool quiet) {
  const sim::Scenario sc = io::LoadScenario(a.scenario);
  io::GenerateDataset(sc, a.out, {a.overwrite, !quiet, a.bag});
  std::printf("dataset written to %s\n", a.out.c_str());
  if (a.bag) std::printf("bag written to %s/drive.bag\n", a.out.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  lidvel::KeepLargeAllocations();
  // Warnings are diagnostics: stderr, so that stdout carries only the results.
  spdlog::set_default_logger(spdlog::stderr_color_mt("lidvel"));
  CLI::App app{"lidvel: velocity of moving objects from oscillating-scan lidar + camera"};
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "no progress output");

  SimulateArgs sa;
  CLI::App* simulate = AddSimulateCommand(app, sa);

  RunArgs ra;
  CLI::App* run = AddRunCommand(app, ra);

  std::vector<std::string> info_bags;
  io::BagOptions info_options;
  auto* info = app.add_subcommand("info", "what a recording (ROS 1 bags, a ROS 2 rosbag2 / .mcap / .db3) holds and which topics `run` would take");
  info->add_option("bags", info_bags, ".bag files of one recording, or one rosbag2 directory, .mcap or .db3 file")->required();
  AddBagOptions(info, info_options);

  std::string eval_dataset, eval_json;
  std::vector<std::string> eval_runs;
  auto* evalc = app.add_subcommand("eval", "score run outputs against a simulated dataset's ground truth");
  evalc->add_option("dataset", eval_dataset, "simulated dataset directory")->required();
  evalc->add_option("runs", eval_runs, "run output directories")->required();
  evalc->add_option("-o,--output", eval_json, "metrics.json path (default: metrics.json in the first run directory)");

  std::string suite_name, suite_out, suite_config;
  std::string suite_detector = "oracle";
  bool suite_overwrite = false;
  auto* suite = app.add_subcommand("suite", "simulate a scenario set, run every method, print the paper-style tables");
  suite->add_option("suite", suite_name, "'library' (the embedded scenario library), 'rotating' (the embedded HDL-64 drives), 'turning' (the library's junction turns and roundabout), one embedded scenario's name, or a directory of scenario YAMLs")->required();
  suite->add_option("-o,--output", suite_out, "output directory")->required();
  suite->add_option("--config", suite_config, "YAML file of options shared by every run");
  suite->add_option("--detector", suite_detector, "detector of every run")->check(CLI::IsMember({"oracle", "cluster"}));
  suite->add_flag("--overwrite", suite_overwrite, "replace an existing output directory");

  std::string demo_out = "lidvel-demo";
  bool demo_overwrite = true;
  auto* demo = app.add_subcommand("demo", "the embedded default: simulate a Livox Horizon drive, run, evaluate, report");
  demo->add_option("-o,--output", demo_out, "output directory (a previous demo output there is replaced, nothing else)");

  std::string bench_dataset, bench_out = "lidvel-bench";
  auto* bench = app.add_subcommand("bench", "time per stage (paper Table IV) and closed-form vs Ceres solver");
  bench->add_option("--dataset", bench_dataset, "dataset to time (default: simulate the embedded demo drive)");
  bench->add_option("-o,--output", bench_out, "work directory (runs, bench.md)");

  auto* options_cmd = app.add_subcommand("options", "print the options reference (docs/options.md): name, kind, default, range");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print and succeed; every usage error exits 1 (README), not CLI11's 104–109.
    app.exit(e);
    return e.get_exit_code() == 0 ? 0 : 1;
  }
  InstallInterruptHandlers();
  try {
    if (*simulate) {
      SimulateCommand(sa, quiet);
    } else if (*run) {
      RunCommand(ra, *run, quiet);
    } else if (*info) {
      std::printf("%s", io::BagInfo(info_bags, info_options).c_str());
    } else if (*evalc) {
      EvalCommand(eval_dataset, eval_runs, eval_json);
    } else if (*suite || *demo) {
      SuiteCommand(*suite ? std::optional<SuiteArgs>(SuiteArgs{suite_name, suite_out, suite_config, suite_detector, suite_overwrite})
                          : std::nullopt,
                   demo_out, demo_overwrite, quiet);
    } else if (*options_cmd) {
      std::printf("%s", pipeline::OptionsMarkdown().c_str());
    } else if (*bench) {
      std::filesystem::create_directories(bench_out);
      const std::string report = io::RunBench(bench_dataset, bench_out, !quiet);
      io::WriteTextAtomic(std::filesystem::path(bench_out) / "bench.md", report);
      std::printf("%s\nwritten to %s/bench.md\n", report.c_str(), bench_out.c_str());
    }
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "lidvel: %s\n", e.what());
    return 128 + e.signal();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lidvel: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
