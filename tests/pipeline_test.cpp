// End to end on simulated ground truth: simulate, run every method, evaluate.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "common/error.hpp"
#include "detect/detection2d.hpp"
#include "detect/file_detector.hpp"
#include "geometry/trajectories.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/eval_run.hpp"
#include "io/pcd.hpp"
#include "io/run_dataset.hpp"
#include "io/run_output.hpp"
#include "io/scenario_yaml.hpp"
#include "io/generate.hpp"
#include "test_util.hpp"
#include "undistort/undistort.hpp"

using namespace lidvel;
namespace fs = std::filesystem;

namespace {

const char* kScenario = R"(
name: e2e
seed: 77
duration_s: 2.5
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05}
camera: {width: 760, height: 284, fx: 484.15, fy: 482.5, cx: 406.55, cy: 143.65, noise_std: 2.0}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 4}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [32, 3.5, 0], yaw_deg: 180}, speed_mps: 8}
  - {id: 2, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [22, -12, 0], yaw_deg: 90}, speed_mps: 7}
static: {random_boxes: 8, area: [-10, 60, -30, 30]}
)";

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("e2e");
    io::GenerateDataset(io::ParseScenario(kScenario, "e2e.yaml"), dataset(), {false, false});
    for (const std::string m : {"none", "centroid", "held", "lidar", "fusion"}) {
      pipeline::PipelineOptions o;
      o.method = m;
      evals_[m] = RunAndEvaluate(dataset(), run(m), o);
    }
  }
  // The pipeline on `ds` into `out` (no progress output), scored against the truth.
  static io::RunEvaluation RunAndEvaluate(const fs::path& ds, const fs::path& out, const pipeline::PipelineOptions& o) {
    io::RunSettings rs;
    rs.progress = false;
    io::RunDataset(ds, out, o, rs);
    return io::EvaluateRun(ds, out);
  }
  static void TearDownTestSuite() { delete tmp_; }
  static fs::path dataset() { return tmp_->path() / "dataset"; }
  static fs::path run(const std::string& m) { return tmp_->path() / ("run_" + m); }

  static test::TempDir* tmp_;
  static std::map<std::string, io::RunEvaluation> evals_;
};
test::TempDir* EndToEnd::tmp_ = nullptr;
std::map<std::string, io::RunEvaluation> EndToEnd::evals_;

}  // namespace

namespace {

// The tracks' mean NEES against a consistent 3-D covariance (E = 3 per record). The records of one
// track are correlated frame to frame, so take the most conservative view — each of the drive's
// two cars one independent draw: the mean of two χ²₃ is χ²₆ / 2, whose 0.1 % and 99.9 % quantiles
// are 0.381 / 2 and 22.46 / 2. The lidar measurement's covariance is inflated by `inflation` and
// by the frames of its window (the run's lidar_window_frames: consecutive windows share frames; the
// box centres' is not), so a track's NEES may sit up to that product below.
void ExpectNeesOfTwoTracks(double nees, const std::string& method, double inflation, const fs::path& run_dir) {
  std::ifstream in(run_dir / "run.json");
  const int window_frames = nlohmann::json::parse(in).value("lidar_window_frames", 0);
  ASSERT_GE(window_frames, 1) << method;
  EXPECT_GT(nees, 0.381 / 2 / (inflation * window_frames)) << method << ": the covariance is far too wide";
  EXPECT_LT(nees, 22.46 / 2) << method << ": the covariance is overconfident";
}

// The drive's cars go straight at constant speed, so a corrected point is off where it truly was
// at the frame start by exactly (t_i − t0)(v̂ − v) — kinematics, not a fit: its mean over a record
// is at most the frame length T times the velocity error of the track that corrected it (the
// sensor noise is carried along with the point and cancels; the box, the heading and the ego do
// not enter; the mean of t_i − t0 is about T/2, so the bound has a factor 2 to spare). A
// correction made with another velocity than the one reported, or at another reference time,
// breaks it. Uncorrected records (mpe = mpe_raw: the track not yet significant) are not bound.
void ExpectPointErrorFromTheVelocityError(const std::vector<eval::ObjectFrameRecord>& records, const std::string& method) {
  const double T = 0.1;   // the drive's frames: 10 Hz
  int checked = 0;
  for (const auto& r : records) {
    if (r.mpe == r.mpe_raw) continue;
    ++checked;
    EXPECT_LE(r.mpe, T * (r.v_est - r.v_gt).norm() + 1e-4) << method << " frame " << r.frame << " object " << r.gt_id;
  }
  EXPECT_GT(checked, 30) << method;
}

}  // namespace

TEST_F(EndToEnd, LidarVelocityCorrectsTheSmear) {
  const auto raw = eval::Summarize(evals_["none"].records);
  const auto lidar = eval::Summarize(evals_["lidar"].records);
  ASSERT_GT(lidar.n, 30);
  // Raw: the smear of 7-8 m/s over a 100 ms frame, tens of centimetres.
  EXPECT_GT(raw.mpe_raw, 0.15);
  // Corrected: at most a fifth of it, and within 5 cm.
  EXPECT_LT(lidar.mpe, 0.2 * lidar.mpe_raw);
  EXPECT_LT(lidar.mpe, 0.05);
  EXPECT_LT(lidar.v_median, 0.5);
  ExpectNeesOfTwoTracks(lidar.nees, "lidar", velocity::LidarVelocityOptions{}.covariance_inflation, run("lidar"));
  ExpectPointErrorFromTheVelocityError(evals_["lidar"].records, "lidar");
  for (const auto& o : evals_["lidar"].objects) {
    if (o.frames_tracked < 5) continue;
    EXPECT_GE(o.crisp_corrected, o.crisp_raw) << "object " << o.gt_id;
    // Nothing corrects better than the truth (up to the kernel's sampling noise).
    EXPECT_LE(o.crisp_corrected, o.crisp_truth + 0.01) << "object " << o.gt_id;
  }
  EXPECT_EQ(evals_["lidar"].tracking.id_switches, 0);
}

TEST_F(EndToEnd, ThePapersCostCorrectsTheSmearWithAnHonestCovariance) {
  // lidar.cost: variance (the paper's cost) through the whole pipeline: the same noise-model
  // bounds as the planar cost's, and a correction that removes most of the smear.
  pipeline::PipelineOptions o;
  o.lidar.cost = velocity::Cost::kVariance;
  const io::RunEvaluation e = RunAndEvaluate(dataset(), tmp_->path() / "run_variance", o);
  const auto s = eval::Summarize(e.records);
  ASSERT_GT(s.n, 30);
  EXPECT_LT(s.mpe, 0.2 * s.mpe_raw);
  ExpectNeesOfTwoTracks(s.nees, "variance", o.lidar.variance_covariance_inflation, tmp_->path() / "run_variance");
  ExpectPointErrorFromTheVelocityError(e.records, "variance");
  EXPECT_EQ(e.tracking.id_switches, 0);
}

TEST_F(EndToEnd, TheCameraSharpensTheTangentialVelocity) {
  const auto lidar = eval::Summarize(evals_["lidar"].records);
  const auto fused = eval::Summarize(evals_["fusion"].records);
  ASSERT_EQ(fused.n, lidar.n);
  EXPECT_LE(fused.v_rmse_tangential, lidar.v_rmse_tangential);
  ExpectNeesOfTwoTracks(fused.nees, "fusion", velocity::LidarVelocityOptions{}.covariance_inflation, run("fusion"));
  ExpectPointErrorFromTheVelocityError(evals_["fusion"].records, "fusion");
  std::ifstream in(run("fusion") / "run.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_GT(j["camera"]["camera_used"].get<int>(), 10);
}

TEST_F(EndToEnd, EveryMethodTracksBothCars) {
  for (const auto& [m, e] : evals_) {
    EXPECT_GT(e.tracking.matched, 0.8 * e.tracking.gt_object_frames) << m;
    EXPECT_EQ(e.tracking.false_positives, 0) << m;
  }
  // Held's inter-frame alignment corrects most of the smear, the intra-frame lidar cost more.
  const auto held = eval::Summarize(evals_["held"].records);
  EXPECT_LT(held.mpe, 0.5 * held.mpe_raw);
  EXPECT_LT(held.v_median, 1.0);
  // The raw baseline reports no velocity: its error is the objects' speed.
  EXPECT_GT(eval::Summarize(evals_["none"].records).v_median, 6.0);
}

TEST_F(EndToEnd, SameInputsGiveByteIdenticalOutputs) {
  pipeline::PipelineOptions o;
  io::RunSettings rs;
  rs.progress = false;
  const fs::path again = tmp_->path() / "again";
  io::RunDataset(dataset(), again, o, rs);
  EXPECT_EQ(test::ReadText(again / "tracks.csv"), test::ReadText(run("lidar") / "tracks.csv"));
  for (const auto& e : fs::directory_iterator(again / "clouds"))
    EXPECT_EQ(test::ReadText(e.path()), test::ReadText(run("lidar") / "clouds" / e.path().filename())) << e.path();
}

TEST_F(EndToEnd, FusionIsByteIdenticalOnOneThreadAndOnAll) {
  // The camera stage runs the objects in parallel (oneTBB) and the simulator and the detectors
  // too: one thread must give the very bytes the default pool gave.
  pipeline::PipelineOptions o;
  o.method = "fusion";
  io::RunSettings rs;
  rs.progress = false;
  const fs::path one = tmp_->path() / "fusion_one_thread";
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    io::RunDataset(dataset(), one, o, rs);
  }
  EXPECT_EQ(test::ReadText(one / "tracks.csv"), test::ReadText(run("fusion") / "tracks.csv"));
  for (const auto& e : fs::directory_iterator(one / "clouds"))
    EXPECT_EQ(test::ReadText(e.path()), test::ReadText(run("fusion") / "clouds" / e.path().filename())) << e.path();
}

TEST_F(EndToEnd, ABadFrameIsSkippedCountedAndReported) {
  const fs::path bad = tmp_->path() / "bad_dataset";
  fs::copy(dataset(), bad, fs::copy_options::recursive);
  test::WriteText(bad / "lidar" / "000005.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\n");
  auto cols = io::ReadPcd((bad / "lidar" / "000007.pcd").string());
  cols[4].values[3] = 0.5;  // a point time outside [0, 0.1)
  io::WritePcd((bad / "lidar" / "000007.pcd").string(), cols);
  pipeline::PipelineOptions o;
  io::RunSettings rs;
  rs.progress = false;
  const io::RunSummary s = io::RunDataset(bad, tmp_->path() / "bad_run", o, rs);
  EXPECT_EQ(s.frames_skipped, 2);
  std::ifstream in(tmp_->path() / "bad_run" / "run.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["frames"]["skipped"].get<int>(), 2);
  EXPECT_NE(j["skipped"][0]["error"].get<std::string>().find("000005.pcd"), std::string::npos);
  EXPECT_NE(j["skipped"][1]["error"].get<std::string>().find("field 't'"), std::string::npos);
  // Strict: the first bad frame stops the run, and no output directory is left behind.
  rs.strict = true;
  EXPECT_THROW(io::RunDataset(bad, tmp_->path() / "strict_run", o, rs), InputError);
  EXPECT_FALSE(fs::exists(tmp_->path() / "strict_run"));
  EXPECT_FALSE(fs::exists(tmp_->path() / "strict_run.partial"));
}

TEST_F(EndToEnd, PosesThatDoNotCoverAFrameAreAnError) {
  const fs::path bad = tmp_->path() / "short_poses";
  fs::copy(dataset(), bad, fs::copy_options::recursive);
  // Keep only the INS rows before t = 1.0 s: frames from 1.0 s on are not covered.
  std::ifstream in(bad / "poses.csv");
  std::string line, kept;
  std::getline(in, line);
  kept = line + "\n";
  while (std::getline(in, line))
    if (std::stod(line.substr(0, line.find(','))) < 1.0) kept += line + "\n";
  in.close();
  test::WriteText(bad / "poses.csv", kept);
  pipeline::PipelineOptions o;
  io::RunSettings rs;
  rs.progress = false;
  const io::RunSummary s = io::RunDataset(bad, tmp_->path() / "short_run", o, rs);
  // The last kept pose is at 0.995 s, so frame 9 ([0.9, 1.0]) is already uncovered: 9..24.
  EXPECT_EQ(s.frames_skipped, 16);
  EXPECT_EQ(s.frames_processed, 9);
  std::ifstream j_in(tmp_->path() / "short_run" / "run.json");
  const auto j = nlohmann::json::parse(j_in);
  EXPECT_NE(j["skipped"][0]["error"].get<std::string>().find("poses do not cover the frame"), std::string::npos);
}

TEST_F(EndToEnd, ClusterDetectorTracksTheMovingCars) {
  pipeline::PipelineOptions o;
  o.detector = "cluster";
  const auto e = RunAndEvaluate(dataset(), tmp_->path() / "cluster", o);
  EXPECT_GT(e.tracking.matched, 0.7 * e.tracking.gt_object_frames);
  EXPECT_EQ(e.tracking.id_switches, 0);
  // The oncoming car, met head-on at 30 m, starts with a velocity 8 m/s off: its smeared returns
  // give the estimator started from the prediction no plane (or the wrong one). The recovery
  // search brings it in (MPE 0.13 × raw; without it 0.30 ×).
  EXPECT_LT(eval::Summarize(e.records).mpe, 0.2 * eval::Summarize(e.records).mpe_raw);
}

TEST(FileDetector, CornersGiveBackTheBox) {
  Box3 b;
  b.bottom_center = Vec3(12, -3, 0.2);
  b.yaw = 0.7;
  b.l = 4.4;
  b.w = 1.9;
  b.h = 1.5;
  const auto c = b.Corners();
  std::array<Vec3, 8> corners;
  std::copy(c.begin(), c.end(), corners.begin());
  const Box3 r = detect::BoxFromCorners(corners);
  EXPECT_LT((r.bottom_center - b.bottom_center).norm(), 1e-9);
  EXPECT_NEAR(std::abs(WrapAngle(2 * (r.yaw - b.yaw))), 0.0, 1e-9);  // heading up to the flip
  EXPECT_NEAR(r.l, 4.4, 1e-9);
  EXPECT_NEAR(r.w, 1.9, 1e-9);
  EXPECT_NEAR(r.h, 1.5, 1e-9);
  // The faces listed top first give the same box.
  std::array<Vec3, 8> flipped;
  for (int i = 0; i < 4; ++i) {
    flipped[i] = corners[i + 4];
    flipped[i + 4] = corners[i];
  }
  EXPECT_LT((detect::BoxFromCorners(flipped).bottom_center - b.bottom_center).norm(), 1e-9);
}

TEST(FileDetector, YamlRoundTripAndErrors) {
  test::TempDir tmp("det3d");
  detect::CornerBox cb;
  cb.cls = "car";
  cb.score = 0.8;
  for (int i = 0; i < 8; ++i) cb.corners[i] = Vec3(i, 2 * i, 0.5 * i);
  test::WriteText(tmp / "000003.yaml", io::Detection3dYaml({cb, cb}));
  const auto all = io::ReadDetectionDirectory(tmp.path());
  ASSERT_EQ(all.at(3).size(), 2u);
  EXPECT_NEAR(all.at(3)[1].corners[7].y(), 14, 1e-9);
  test::WriteText(tmp / "000004.yaml", "ob_num: 1\nob1: {class: car, confidence: 0.5, points: [1, 2, 3]}\n");
  try {
    io::ReadDetectionDirectory(tmp.path());
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000004.yaml: field 'ob1.points'"), std::string::npos) << e.what();
  }
}

namespace {

// Each frame's true mid-frame boxes as detection_3d YAML in the lidar frame (DATASET/detections/),
// as an external detector would write them; object `lost_id`'s left out in the frames `lost`.
void WriteTruthDetections(const fs::path& ds_dir, int lost_id = 0, const std::set<int>& lost = {}) {
  const io::Dataset ds = io::Dataset::Open(ds_dir);
  const Trajectories truth(ds.gt_objects());
  fs::create_directories(ds_dir / "detections");
  for (const auto& f : ds.frames()) {
    const double t_mid = 0.5 * (f.t0 + f.t1);
    const Iso3 T_L_W = (ds.poses().At(t_mid) * ds.info().T_B_L).inverse();
    std::vector<detect::CornerBox> boxes;
    for (int id : truth.ids()) {
      if (id == lost_id && lost.count(f.frame)) continue;
      const auto s = truth.At(id, t_mid);
      detect::CornerBox cb;
      cb.cls = s->cls;
      const auto c = s->box.Corners();
      for (int i = 0; i < 8; ++i) cb.corners[i] = T_L_W * c[i];
      boxes.push_back(cb);
    }
    test::WriteText(ds_dir / "detections" / (io::FrameName(f.frame) + ".yaml"), io::Detection3dYaml(boxes));
  }
}

}  // namespace

TEST_F(EndToEnd, FileDetectorFromBoxesOnDisk) {
  // Each frame's true mid-frame boxes written as an external detector would, and run on them.
  const fs::path ds_dir = tmp_->path() / "with_detections";
  fs::copy(dataset(), ds_dir, fs::copy_options::recursive);
  WriteTruthDetections(ds_dir);
  pipeline::PipelineOptions o;
  o.detector = "file";
  const auto e = RunAndEvaluate(ds_dir, tmp_->path() / "file_run", o);
  EXPECT_GT(e.tracking.matched, 0.8 * e.tracking.gt_object_frames);
  EXPECT_EQ(e.tracking.id_switches, 0);
  const auto s = eval::Summarize(e.records);
  EXPECT_LT(s.mpe, 0.2 * s.mpe_raw);
  // Without the directory: a clear error naming it.
  fs::remove_all(ds_dir / "detections");
  try {
    RunAndEvaluate(ds_dir, tmp_->path() / "file_run2", o);
    ADD_FAILURE();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("detections"), std::string::npos);
  }
}

namespace {

// Each frame's truth boxes at the image time (t0) projected into the image, as a 2D detector
// would give them (a little looser than the silhouette), written as detection_2d YAML.
void WriteTruth2dDetections(const fs::path& ds_dir) {
  const io::Dataset ds = io::Dataset::Open(ds_dir);
  const Trajectories truth(ds.gt_objects());
  fs::create_directories(ds_dir / "detections_2d");
  for (const auto& f : ds.frames()) {
    const Iso3 T_W_C = ds.poses().At(f.t0) * ds.info().T_B_C;
    std::vector<detect::Box2D> boxes;
    for (int id : truth.ids()) {
      const auto s = truth.At(id, f.t0);
      if (!s) continue;
      if (auto b = detect::ProjectBox(s->box, T_W_C, *ds.info().camera)) {
        b->cls = s->cls;
        b->score = 0.9;
        boxes.push_back(*b);
      }
    }
    test::WriteText(ds_dir / "detections_2d" / (io::FrameName(f.frame) + ".yaml"), io::Detection2dYaml(boxes));
  }
}

}  // namespace

TEST_F(EndToEnd, TwoDimensionalDetectionsAloneTrackThroughTheFrustum) {
  // Only detection_2d on disk: every 3D box comes from its 2D box's frustum.
  const fs::path ds_dir = tmp_->path() / "with_2d";
  fs::copy(dataset(), ds_dir, fs::copy_options::recursive);
  WriteTruth2dDetections(ds_dir);
  pipeline::PipelineOptions o;
  o.detector = "file";
  const auto e = RunAndEvaluate(ds_dir, tmp_->path() / "run_2d", o);
  EXPECT_GT(e.tracking.matched, 0.8 * e.tracking.gt_object_frames);
  EXPECT_EQ(e.tracking.id_switches, 0);
  const auto s = eval::Summarize(e.records);
  ASSERT_GT(s.n, 20);
  // A frustum box follows the visible part like a cluster box; the velocity comes from the lidar.
  EXPECT_LT(s.v_median, 0.5);
  EXPECT_LT(s.mpe, 0.2 * s.mpe_raw);

  // Oracle 3D boxes with the 2D boxes as camera ROIs: the fusion still uses the camera.
  o.detector = "oracle";
  o.detector_2d = "file";
  o.method = "fusion";
  const auto ef = RunAndEvaluate(ds_dir, tmp_->path() / "run_2d_fusion", o);
  const auto sf = eval::Summarize(ef.records);
  const auto lidar = eval::Summarize(evals_["lidar"].records);
  EXPECT_LE(sf.v_rmse_tangential, lidar.v_rmse_tangential);
  std::ifstream in(tmp_->path() / "run_2d_fusion" / "run.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_GT(j["camera"]["camera_used"].get<int>(), 10);

  // detector_2d file without the directory: a clear error naming it.
  fs::remove_all(ds_dir / "detections_2d");
  try {
    RunAndEvaluate(ds_dir, tmp_->path() / "run_2d_missing", o);
    ADD_FAILURE();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("detections_2d"), std::string::npos) << err.what();
  }
  EXPECT_FALSE(fs::exists(tmp_->path() / "run_2d_missing"));
}

namespace {

// A queue ahead of the ego (cal_following's drive at another seed): the car 30 m ahead is seen
// over the roof of the one at 14 m, a few dozen returns that rarely give a lidar velocity.
const char* kQueue = R"(
name: queue
seed: 5151
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 8}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [46, 3.6, 0], yaw_deg: 180}, speed_mps: 10}
  - {id: 2, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [62, 3.5, 0], yaw_deg: 180}, speed_mps: 10}
  - {id: 3, class: truck, size: [5.8, 2.1, 2.4], start: {xyz: [70, 7.2, 0], yaw_deg: 180}, speed_mps: 8}
  - {id: 4, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [84, 7.0, 0], yaw_deg: 180}, speed_mps: 8}
  - {id: 5, class: car, size: [4.5, 1.8, 1.45], start: {xyz: [14, 0, 0], yaw_deg: 0}, speed_mps: 9}
  - {id: 6, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [30, 0.2, 0], yaw_deg: 0}, speed_mps: 9}
static: {random_boxes: 12, area: [-10, 100, -40, 40]}
)";

// The queue drive run twice with the cluster detector and `fusion`, configure(k, options) setting
// run k's options: each run's RMS of `error` over the far car's (object 6's) records from its
// track's camera.without_lidar_min_updates-th update (where the camera without a lidar velocity
// may be asked), and its run.json.
struct QueueRuns {
  std::array<double, 2> rms{};
  std::array<nlohmann::json, 2> run;
};

template <class Configure, class Error>
QueueRuns RunTheQueueTwice(const char* name, Configure configure, Error error) {
  const test::TempDir tmp(name);
  const auto ds = tmp.path() / "dataset";
  io::GenerateDataset(io::ParseScenario(kQueue, "queue.yaml"), ds, {false, false});
  io::RunSettings rs;
  rs.progress = false;
  QueueRuns out;
  for (size_t k = 0; k < 2; ++k) {
    pipeline::PipelineOptions o;
    o.method = "fusion";
    o.detector = "cluster";
    configure(k, o);
    const auto dir = tmp.path() / ("run" + std::to_string(k));
    io::RunDataset(ds, dir, o, rs);
    const io::RunEvaluation e = io::EvaluateRun(ds, dir);
    double se = 0;
    int n = 0;
    for (const auto& r : e.records)
      if (r.gt_id == 6 && r.track_age >= o.camera.without_lidar_min_updates) {
        se += error(r) * error(r);
        ++n;
      }
    EXPECT_GT(n, 10);
    out.rms[k] = std::sqrt(se / std::max(n, 1));
    std::ifstream in(dir / "run.json");
    out.run[k] = nlohmann::json::parse(in);
  }
  return out;
}

}  // namespace

// camera.without_lidar: the far car's frames without a lidar velocity still get the camera's
// velocity across the line of sight, seeded and gated by the prediction.
TEST(CameraWithoutLidar, ACarSeenOverTheRoofOfTheOneInFrontKeepsItsVelocityAcrossTheLineOfSight) {
  const QueueRuns q = RunTheQueueTwice(
      "queue",
      [](size_t k, pipeline::PipelineOptions& o) {
        o.camera.without_lidar = k == 1;
        o.lidar_window_frames = 1;   // two frames give most of these frames a lidar velocity (next test)
      },
      [](const eval::ObjectFrameRecord& r) { return r.tangential_error(); });
  EXPECT_EQ(q.run[0]["camera"].value("camera_asked_without_lidar", 0), 0);
  EXPECT_GT(q.run[1]["camera"].value("camera_asked_without_lidar", 0), 5);
  // Measured at seeds 4242, 5151, 6262: 0.041 → 0.037, 0.041 → 0.040, 0.092 → 0.070 m/s (0a77094
  // and on; 0.051 → 0.047, 0.062 → 0.051, 0.083 → 0.063 before).
  EXPECT_LT(q.rms[1], q.rms[0]);
  // One camera velocity at 30 m: 0.2 px of flow floor (0.06 m/s at f = 968 px over 0.1 s) and
  // 0.02° of pose noise per image (0.15 m/s), σ ≈ 0.16 m/s; the filter averages several.
  EXPECT_LT(q.rms[1], 0.16);
}

// lidar_window_frames: on an oscillating lidar the estimate takes this frame's returns and the
// previous frame's (2, the default decided from the first frame) rather than one frame's. The far
// car's few dozen returns then measure its velocity along the line of sight (the camera measures it
// across; the boxes of its partial views hardly at all).
TEST(LidarWindow, ACarSeenOverTheRoofOfTheOneInFrontGetsItsRadialVelocityFromTwoFrames) {
  const QueueRuns q = RunTheQueueTwice(
      "queue_window", [](size_t k, pipeline::PipelineOptions& o) { o.lidar_window_frames = k == 1 ? 0 : 1; },
      [](const eval::ObjectFrameRecord& r) { return r.radial_error(); });
  EXPECT_EQ(q.run[0].value("lidar_window_frames", 0), 1);
  EXPECT_EQ(q.run[1].value("lidar_window_frames", 0), 2);
  // Measured at seeds 4242, 5151, 6262: 0.37 → 0.039, 0.24 → 0.047, 0.21 → 0.063 m/s.
  EXPECT_LT(q.rms[1], 0.5 * q.rms[0]);
  // One two-frame estimate: 0.02 m of range noise on a face seen 0.1 s apart, 0.28 m/s a pair of
  // returns, ≈ 0.06 m/s on a patch's 20 or more; the filter averages several.
  EXPECT_LT(q.rms[1], 0.15);
}

// The oncoming car's box is left out of the detections in two frames in a row (a detector that
// lost it): its confirmed, moving track coasts through them, and its predicted box, where it was
// at each return's time, still carries the car's returns, corrected with the track
// (undistort.absorb_coasting_frames 2); with 0 they stay smeared. The car goes straight at 8 m/s,
// so each return's correction is v (t_ref − t_i); the coasting track's velocity is off by its
// error (≲ 0.3 m/s after 13 frames), so the correction is off by at most 0.1 s × that. Every
// return clear of the road is carried (the box's margin, 0.2 m, holds the prediction's error).
TEST_F(EndToEnd, ACoastingMovingTrackStillCorrectsItsReturns) {
  const fs::path ds_dir = tmp_->path() / "lost_detections";
  fs::copy(dataset(), ds_dir, fs::copy_options::recursive);
  const std::set<int> lost = {13, 14};
  WriteTruthDetections(ds_dir, 1, lost);
  const io::Dataset ds = io::Dataset::Open(ds_dir);
  const Trajectories truth(ds.gt_objects());
  pipeline::PipelineOptions o;
  o.detector = "file";
  std::map<int, fs::path> runs;
  for (int frames : {0, 2}) {
    o.undistort.absorb_coasting_frames = frames;
    runs[frames] = tmp_->path() / ("coasting_" + std::to_string(frames));
    io::RunSettings rs;
    rs.progress = false;
    io::RunDataset(ds_dir, runs[frames], o, rs);
  }
  for (int k : lost) {
    const auto& f = ds.frames()[static_cast<size_t>(k)];
    const PointCloud raw = ds.LoadCloud(static_cast<size_t>(k));
    const std::vector<int32_t> labels = ds.LoadLabels(static_cast<size_t>(k));
    const std::string name = io::FrameName(f.frame) + ".pcd";
    const io::CorrectedCloud off = io::ReadCorrectedCloud((runs[0] / "clouds" / name).string());
    const io::CorrectedCloud on = io::ReadCorrectedCloud((runs[2] / "clouds" / name).string());
    ASSERT_EQ(off.xyz.size(), raw.size());
    ASSERT_EQ(on.xyz.size(), raw.size());
    const double t_ref = undistort::ReferenceTime(o.undistort, f.t0, f.t1);
    // The returns clear of the road: the predicted box's bottom raised by the absorption's 0.25 m,
    // and 2.5 σ of the range noise (0.02 m) more.
    const double floor = truth.At(1, f.t0)->box.bottom_center.z() + 0.25 + 0.05;
    int car = 0, high = 0, carried = 0, carried_high = 0, carried_before = 0;
    double off_by = 0;
    for (size_t i = 0; i < raw.size(); ++i) {
      if (labels[i] != 1) continue;
      ++car;
      carried_before += off.track[i] >= 0;
      high += off.xyz[i].z() >= floor;
      if (on.track[i] < 0) continue;
      carried_high += off.xyz[i].z() >= floor;
      ++carried;
      const Vec3 v = truth.At(1, f.t0 + raw.t[i])->velocity;
      off_by += (on.xyz[i] - off.xyz[i] - v * (t_ref - f.t0 - raw.t[i])).norm();
    }
    ASSERT_GT(car, 30) << "frame " << k;
    EXPECT_EQ(carried_before, 0) << "frame " << k << ": without coasting, no track holds the lost car's returns";
    EXPECT_GT(high, car / 2) << "frame " << k;
    EXPECT_EQ(carried_high, high) << "frame " << k;
    EXPECT_LT(off_by / std::max(carried, 1), 0.1 * 0.3) << "frame " << k;
  }
}
