// 2D detections: IoU, projection, 2D–3D association, the detection_2d YAML, the ONNX decoding
// (on tiny YOLO-shaped graphs built with Debian's python3-onnx), the frustum cut.
#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/core.hpp>

#include "common/error.hpp"
#include "detect/camera_aided.hpp"
#include "detect/onnx_detector.hpp"
#include "io/detections_yaml.hpp"
#include "io/files.hpp"
#include "test_util.hpp"

using namespace lidvel;
namespace fs = std::filesystem;

namespace {

// The tiny graph of tests/data/make_tiny_yolo.py in `layout`, written under `dir`.
fs::path TinyYolo(const test::TempDir& dir, const std::string& layout) {
  const fs::path out = dir / ("tiny_" + layout + ".onnx");
  const std::string cmd = std::string(LIDVEL_PYTHON) + " " + test::SourceDir() + "/tests/data/make_tiny_yolo.py " +
                          out.string() + " " + layout;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << " (needs python3-onnx: scripts/install-deps.sh)";
  return out;
}

detect::OnnxOptions TinyOptions(const fs::path& model) {
  detect::OnnxOptions o;
  o.model = model.string();
  o.class_names = "pedestrian,cyclist,car";
  return o;
}

// The model read as the pipeline reads it: the bytes by io/, the net by the detector.
detect::OnnxDetector2D LoadOnnx(const detect::OnnxOptions& o) {
  return detect::OnnxDetector2D(o, io::ReadBinaryFile(o.model, "onnx.model"));
}

void ExpectBox(const detect::Box2D& b, double x1, double y1, double x2, double y2, const std::string& cls, double score) {
  EXPECT_NEAR(b.x1, x1, 0.05);
  EXPECT_NEAR(b.y1, y1, 0.05);
  EXPECT_NEAR(b.x2, x2, 0.05);
  EXPECT_NEAR(b.y2, y2, 0.05);
  EXPECT_EQ(b.cls, cls);
  EXPECT_NEAR(b.score, score, 2e-3);
}

}  // namespace

TEST(Detection2D, IouProjectionAndAssociation) {
  // Two 10×10 squares overlapping by 5×10: IoU = 50 / 150.
  EXPECT_NEAR(detect::Iou2D({0, 0, 10, 10}, {5, 0, 15, 10}), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(detect::Iou2D({0, 0, 10, 10}, {20, 0, 30, 10}), 0.0);
  // A camera at the origin looking along +z (identity pose), f = 100, centre (50, 50): a cube of
  // side 2 centred 10 m ahead spans x, y ∈ [−1, 1] at depths 9 and 11 → u ∈ [50 − 100/9, 50 + 100/9].
  CameraIntrinsics K{100, 100, 100, 100, 50, 50};
  Box3 cube;
  cube.bottom_center = Vec3(0, 0, 9);   // the box's z is the camera's depth here: "bottom" at 9
  cube.l = 2;
  cube.w = 2;
  cube.h = 2;
  cube.yaw = 0;
  const auto p = detect::ProjectBox(cube, Iso3::Identity(), K);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x1, 50 - 100.0 / 9, 1e-9);
  EXPECT_NEAR(p->x2, 50 + 100.0 / 9, 1e-9);
  EXPECT_NEAR(p->y1, 50 - 100.0 / 9, 1e-9);
  EXPECT_NEAR(p->y2, 50 + 100.0 / 9, 1e-9);
  cube.bottom_center.z() = -5;          // behind the camera
  EXPECT_FALSE(detect::ProjectBox(cube, Iso3::Identity(), K));
  // Association: the 2D boxes in the other order, one projected box with no partner, one
  // 2D box overlapping too little.
  const std::vector<std::optional<detect::Box2D>> proj = {detect::Box2D{0, 0, 10, 10}, detect::Box2D{50, 0, 60, 10},
                                                          std::nullopt, detect::Box2D{100, 0, 110, 10}};
  const std::vector<detect::Box2D> boxes = {{51, 0, 61, 10}, {1, 1, 11, 11}, {108, 0, 118, 10}};
  const auto m = detect::AssociateByIou(proj, boxes, 0.3);
  EXPECT_EQ(m, (std::vector<int>{1, 0, -1, -1}));
  EXPECT_EQ(detect::CanonicalClass("Person"), "pedestrian");
  EXPECT_EQ(detect::CanonicalClass("bus"), "truck");
  EXPECT_EQ(detect::CanonicalClass("bicycle"), "cyclist");
}

TEST(Detection2D, YamlFilesByFrameOrImageTime) {
  test::TempDir tmp("det2d");
  const std::vector<detect::Box2D> boxes = {{10, 20, 110, 80, "car", 0.9}, {300.5, 40, 340, 140, "pedestrian", 0.75}};
  const std::vector<std::pair<int, double>> frames = {{0, 1620000000.0}, {1, 1620000000.1}, {2, 1620000000.2}};
  test::WriteText(tmp / "000002.yaml", io::Detection2dYaml(boxes));
  // The published dataset's layout: named by the image time, with its own class names.
  test::WriteText(tmp / "1620000000.099000000.yaml",
                  "ob_num: 1\nob1: {object_name: person, confidence_score: 0.6, bbox_x1: 5, bbox_x2: 25, bbox_y1: 7, bbox_y2: 60}\n");
  test::WriteText(tmp / "1620000009.000000000.yaml", "ob_num: 0\n");   // no lidar frame at that time
  const auto d = io::ReadDetection2dDirectory(tmp.path(), frames, 0.1);
  EXPECT_EQ(d.unmatched_files, 1);
  ASSERT_EQ(d.boxes.at(2).size(), 2u);
  EXPECT_NEAR(d.boxes.at(2)[1].x1, 300.5, 1e-9);
  EXPECT_EQ(d.boxes.at(2)[1].cls, "pedestrian");
  ASSERT_EQ(d.boxes.at(1).size(), 1u);
  EXPECT_EQ(d.boxes.at(1)[0].cls, "pedestrian");
  EXPECT_NEAR(d.boxes.at(1)[0].y2, 60, 1e-9);
  // A bad file costs its frame only; its error names the file and the key.
  test::WriteText(tmp / "000000.yaml", "ob_num: 1\nob1: {object_name: car, bbox_x1: 50, bbox_x2: 40, bbox_y1: 0, bbox_y2: 9}\n");
  const auto bad = io::ReadDetection2dDirectory(tmp.path(), frames, 0.1);
  ASSERT_EQ(bad.bad_frames.count(0), 1u);
  EXPECT_EQ(bad.boxes.count(0), 0u);
  EXPECT_EQ(bad.boxes.at(2).size(), 2u);
  EXPECT_NE(bad.bad_frames.at(0).find("000000.yaml: field 'ob1.bbox_x2'"), std::string::npos) << bad.bad_frames.at(0);
  fs::remove(tmp / "000000.yaml");
  test::WriteText(tmp / "frame_a.yaml", "ob_num: 0\n");
  EXPECT_THROW(io::ReadDetection2dDirectory(tmp.path(), frames, 0.1), InputError);
  EXPECT_THROW(io::ReadDetection2dDirectory(tmp / "missing", frames, 0.1), InputError);
}

TEST(OnnxDetector, DecodesNmsAndScalesYolov5) {
  test::TempDir tmp("onnx5");
  detect::OnnxDetector2D det = LoadOnnx(TinyOptions(TinyYolo(tmp, "yolov5")));
  // 1520×568 letterboxed into 640×640: scale 640/1520 in x, 239/568 in y, 200 rows of padding on
  // top. Box A (320, 300, 100, 60) → x (270, 370)·1520/640, y (270 − 200, 330 − 200)·568/239.
  const double sy = 568.0 / 239.0, sx = 1520.0 / 640.0;
  const cv::Mat black(568, 1520, CV_8UC3, cv::Scalar::all(0));
  const auto b = det.DetectImage(black);
  ASSERT_EQ(b.size(), 2u);
  ExpectBox(b[0], 270 * sx, 70 * sy, 370 * sx, 130 * sy, "car", 0.855);          // A; B suppressed
  ExpectBox(b[1], 310 * sx, 60 * sy, 350 * sx, 140 * sy, "pedestrian", 0.81);   // C, another class
  // D's objectness is −0.2 + the input's mean: the grey padding (401 of 640 rows at 114/255) plus
  // the image. Black: 0.080 × 0.9 < 0.25, dropped. White: (0.2801 + 239/640 − 0.2) × 0.9 = 0.408.
  const cv::Mat white(568, 1520, CV_8UC3, cv::Scalar::all(255));
  const auto w = det.DetectImage(white);
  ASSERT_EQ(w.size(), 3u);
  const double pad_mean = 401.0 / 640.0 * 114.0 / 255.0;
  ExpectBox(w[2], 75 * sx, 35 * sy, 125 * sx, 65 * sy, "car", (pad_mean + 239.0 / 640.0 - 0.2) * 0.9);
}

TEST(OnnxDetector, DecodesYolov8AndRefusesBadModels) {
  test::TempDir tmp("onnx8");
  detect::OnnxDetector2D det = LoadOnnx(TinyOptions(TinyYolo(tmp, "yolov8")));
  const auto b = det.DetectImage(cv::Mat(568, 1520, CV_8UC3, cv::Scalar::all(90)));
  ASSERT_EQ(b.size(), 2u);
  const double sy = 568.0 / 239.0, sx = 1520.0 / 640.0;
  ExpectBox(b[0], 270 * sx, 70 * sy, 370 * sx, 130 * sy, "car", 0.855);
  ExpectBox(b[1], 310 * sx, 60 * sy, 350 * sx, 140 * sy, "pedestrian", 0.81);
  // An output no YOLO head has: the error names the model, the field and the shape.
  detect::OnnxDetector2D bad = LoadOnnx(TinyOptions(TinyYolo(tmp, "bad")));
  try {
    bad.DetectImage(cv::Mat(568, 1520, CV_8UC3, cv::Scalar::all(90)));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("shape [1, 128]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("tiny_bad.onnx"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadOnnx(TinyOptions(tmp / "missing.onnx")), InputError);
  test::WriteText(tmp / "corrupt.onnx", "this is not a protobuf");
  try {
    detect::OnnxDetector2D corrupt = LoadOnnx(TinyOptions(tmp / "corrupt.onnx"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.onnx"), std::string::npos) << e.what();
  }
}

TEST(CameraAided, FrustumKeepsTheDominantNearCluster) {
  // Camera at the origin looking along +z. In the 2D box: a pole 5 m away (4 returns), the car's
  // back at 10–11 m (100 returns), the wall behind at 20 m (60 returns); a return outside the box.
  CameraIntrinsics K{200, 200, 100, 100, 100, 100};
  PointCloud pts;
  std::vector<double> height;
  auto add = [&](const Vec3& p) {
    pts.xyz.push_back(p);
    pts.t.push_back(0);
    height.push_back(1.0);
  };
  for (int i = 0; i < 4; ++i) add(Vec3(0.05 * i, 0, 5));
  for (int i = 0; i < 100; ++i) add(Vec3(-0.8 + 0.016 * i, 0.2 * (i % 5) - 0.4, 10 + 0.01 * i));
  for (int i = 0; i < 60; ++i) add(Vec3(-1.5 + 0.05 * i, 0.1 * (i % 6) - 0.3, 20));
  add(Vec3(8, 0, 10));
  pts.line.assign(pts.size(), 0);
  pts.intensity.assign(pts.size(), 0);
  detect::CameraAidedOptions o;
  detect::ClusterOptions g;
  const auto idx = detect::FrustumPoints(pts, height, {80, 80, 120, 120}, Iso3::Identity(), K, o, g);
  ASSERT_EQ(idx.size(), 100u);
  EXPECT_EQ(idx.front(), 4);
  EXPECT_EQ(idx.back(), 103);
  // Ground returns (height below the clearance) never count.
  std::fill(height.begin() + 4, height.begin() + 104, 0.1);
  const auto wall = detect::FrustumPoints(pts, height, {80, 80, 120, 120}, Iso3::Identity(), K, o, g);
  EXPECT_EQ(wall.size(), 60u);
}

namespace {

// Returns every 0.25 m along x and 0.2 m along y over a rectangle, 0.8 m up.
std::vector<Vec3> Patch(double x0, double x1, double y0, double y1) {
  std::vector<Vec3> pts;
  for (double x = x0; x <= x1 + 1e-9; x += 0.25)
    for (double y = y0; y <= y1 + 1e-9; y += 0.2) pts.emplace_back(x, y, 0.8);
  return pts;
}

}  // namespace

TEST(ClusterMerge, AFaceAndTheCabinBehindItAtTheSameBearingsAreOneCar) {
  // Sensor at the origin. A car seen head-on at 40 m: its front face (x = 40, y ±0.9) and, 1.5 m
  // behind across the unlit hood, its cabin (x = 41.5 … 42.5, y ±0.8) — one object. A car in the
  // next lane (y = 3.5) at the same range is at other bearings, and a wall 10 m behind is too far
  // back: both stay apart.
  std::vector<std::vector<Vec3>> clusters = {Patch(40, 40, -0.9, 0.9), Patch(41.5, 42.5, -0.8, 0.8),
                                             Patch(40, 41, 2.6, 4.4), Patch(52, 52, -1.2, 1.2)};
  detect::ClusterOptions o;
  detect::MergeAlongRays(clusters, Vec3::Zero(), o);
  ASSERT_EQ(clusters.size(), 3u);
  EXPECT_EQ(clusters[0].size(), 10u + 5u * 9u);   // the face (10 points) and the cabin (5 × 9)
  // The same two parts 3 m apart in range: beyond merge_gap_m, two clusters.
  std::vector<std::vector<Vec3>> apart = {Patch(40, 40, -0.9, 0.9), Patch(43, 44, -0.8, 0.8)};
  detect::MergeAlongRays(apart, Vec3::Zero(), o);
  EXPECT_EQ(apart.size(), 2u);
}

TEST(ClusterMerge, PartsOnTwoTracksMovingApartAreTwoRoadUsers) {
  // The face and the cabin of the test above, but each lying on a predicted track: tracks moving
  // alike (one car tracked twice) still merge; a pedestrian's track (1.4 m/s across) beside a
  // parked car's does not; with the test off (merge_apart_speed_mps 0) they merge as before.
  auto merged_with = [&](const Vec3& v_face, const Vec3& v_cabin, double apart_speed) {
    std::vector<std::vector<Vec3>> clusters = {Patch(40, 40, -0.9, 0.9), Patch(41.5, 42.5, -0.8, 0.8)};
    detect::FrameContext f;
    f.predicted.push_back({Vec3(40, 0, 0.8), v_face, 1.0});
    f.predicted.push_back({Vec3(42, 0, 0.8), v_cabin, 1.0});
    detect::ClusterOptions o;
    o.merge_apart_speed_mps = apart_speed;
    detect::MergeAlongRays(clusters, Vec3::Zero(), o, nullptr, &f);
    return clusters.size() == 1;
  };
  EXPECT_TRUE(merged_with(Vec3(8, 0, 0), Vec3(8.5, 0, 0), 1.0));    // 0.5 m/s apart: one car
  EXPECT_FALSE(merged_with(Vec3(0, 0, 0), Vec3(0, 1.4, 0), 1.0));   // 1.4 m/s apart: two road users
  EXPECT_TRUE(merged_with(Vec3(0, 0, 0), Vec3(0, 1.4, 0), 0.0));    // the test off
  // Each part goes with its nearest track: a car's track (x = 41, moving) nearer both parts than a
  // parked car's (x = 43.5: 1.5 m from the cabin's centre at 42) is one object; the parked car's
  // track nearer the cabin (x = 42.2) makes the cabin the parked car's.
  auto merged_beside = [&](double parked_x) {
    std::vector<std::vector<Vec3>> clusters = {Patch(40, 40, -0.9, 0.9), Patch(41.5, 42.5, -0.8, 0.8)};
    detect::FrameContext f;
    f.predicted.push_back({Vec3(41, 0, 0.8), Vec3(8, 0, 0), 3.0});
    f.predicted.push_back({Vec3(parked_x, 0, 0.8), Vec3(0, 0, 0), 3.0});
    detect::MergeAlongRays(clusters, Vec3::Zero(), detect::ClusterOptions{}, nullptr, &f);
    return clusters.size() == 1;
  };
  EXPECT_TRUE(merged_beside(43.5));
  EXPECT_FALSE(merged_beside(42.2));
}


namespace {

// A 3D detector that reports one fixed box.
class FixedDetector final : public detect::Detector {
 public:
  explicit FixedDetector(Detection d) : d_(std::move(d)) {}
  std::vector<Detection> Detect(const detect::FrameContext&) override { return {d_}; }
  std::string name() const override { return "fixed"; }

 private:
  Detection d_;
};

}  // namespace

TEST(CameraAided, TheBoxIsMovedToTheImagesTimeBeforeItIsMatched) {
  // Camera at the origin looking along +z (world = camera). A 0.8 m wide box 10 m ahead moving
  // along +x at 10 m/s: the detector's box describes mid-frame (t = 0.05 s, x = 0), the image was
  // taken at t = 0, when the box was 0.5 m to the left. Projected unmoved, the two image boxes
  // overlap by 0.3 of 1.3 m of width (IoU ≈ 0.23 < the 0.3 gate): no ROI. Moved by the track's
  // velocity over −0.05 s, it lands on the 2D box exactly (IoU 1).
  CameraIntrinsics K{400, 400, 200, 200, 200, 200};
  Detection d;
  d.t = 0.05;
  d.box.bottom_center = Vec3(0, 0, 9.5);
  d.box.l = 0.8;
  d.box.w = 0.8;
  d.box.h = 1.0;
  Box3 at_image = d.box;
  at_image.bottom_center.x() -= 0.5;
  const auto image_box = detect::ProjectBox(at_image, Iso3::Identity(), K);
  ASSERT_TRUE(image_box);
  const auto mid_box = detect::ProjectBox(d.box, Iso3::Identity(), K);
  ASSERT_TRUE(mid_box);
  ASSERT_LT(detect::Iou2D(*image_box, *mid_box), 0.3);   // the case the shift exists for
  auto run = [&](const std::vector<detect::FrameContext::PredictedMotion>& predicted) {
    detect::CameraAidedDetector det(std::make_unique<FixedDetector>(d),
                                    std::make_unique<detect::FileDetector2D>(std::map<int, std::vector<detect::Box2D>>{
                                        {0, {*image_box}}}),
                                    detect::CameraAidedOptions{}, detect::ClusterOptions{});
    PointCloud none;
    detect::FrameContext f;
    f.t0 = 0;
    f.t1 = 0.1;
    f.t_image = 0;
    f.points_world = &none;
    f.camera = &K;
    f.predicted = predicted;
    return det.Detect(f);
  };
  EXPECT_FALSE(run({}).at(0).roi) << "no track: the box stays at mid-frame and misses the gate";
  const auto moved = run({{Vec3(0.1, 0, 9.5), Vec3(10, 0, 0), 1.0}});
  ASSERT_TRUE(moved.at(0).roi);
  EXPECT_NEAR(moved.at(0).roi->x1, image_box->x1, 1e-9);
  // A track whose centre is farther than its radius is another object's: its velocity is not used.
  EXPECT_FALSE(run({{Vec3(3, 0, 9.5), Vec3(10, 0, 0), 1.0}}).at(0).roi);
}
