#include "io/scenario_yaml.hpp"

#include <cmath>
#include <fmt/format.h>
#include <set>

#include "io/yaml_util.hpp"
#include "sim/scan_pattern.hpp"

namespace lidvel::io {

namespace {

sim::Mount ParseMount(const YamlContext& y, const YAML::Node& parent, const std::string& path, sim::Mount m) {
  const YAML::Node n = y.Map(parent, "mount", path, false);
  if (!n.IsMap()) return m;
  const std::string p = Join(path, "mount");
  y.CheckKeys(n, p, {"xyz", "rpy_deg"});
  m.xyz = y.Vector3(n, "xyz", p, m.xyz);
  m.rpy_deg = y.Vector3(n, "rpy_deg", p, m.rpy_deg);
  for (int i = 0; i < 3; ++i)
    if (std::abs(m.rpy_deg[i]) > 360) y.Fail(Join(p, "rpy_deg"), "angles must be within ±360 degrees");
  return m;
}

sim::Motion ParseMotion(const YamlContext& y, const YAML::Node& n, const std::string& path, bool is_ego) {
  sim::Motion m;
  const YAML::Node start = y.Map(n, "start", path, !is_ego);
  if (start.IsMap()) {
    const std::string p = Join(path, "start");
    y.CheckKeys(start, p, {"xyz", "yaw_deg"});
    m.start_xyz = y.Vector3(start, "xyz", p, Vec3::Zero(), !is_ego);
    m.start_yaw_deg = y.Number(start, "yaw_deg", p, 0, false, -360, 360);
  }
  m.speed_mps = y.Number(n, "speed_mps", path, 0, false, 0, 70);
  m.accel_mps2 = y.Number(n, "accel_mps2", path, 0, false, -10, 10);
  m.yaw_rate_dps = y.Number(n, "yaw_rate_dps", path, 0, false, -90, 90);
  return m;
}

// `ground:` — the street's kerbs and slopes (sim::Terrain).
sim::Terrain ParseGround(const YamlContext& y, const YAML::Node& g) {
  y.CheckKeys(g, "ground", {"kerb_y_m", "kerb_height_m", "slope_y_m", "slope_grade"});
  sim::Terrain t;
  auto pair = [&](const char* key, double* out) {
    const auto v = y.Numbers(g, key, "ground", 2);
    if (v.empty()) return;
    if (v[0] >= v[1]) y.Fail(std::string("ground.") + key, "expected [right, left] with right < left (world y, m)");
    out[0] = v[0], out[1] = v[1];
  };
  pair("kerb_y_m", t.kerb_y_m);
  pair("slope_y_m", t.slope_y_m);
  t.kerb_height_m = y.Number(g, "kerb_height_m", "ground", 0, false, 0, 1);
  t.slope_grade = y.Number(g, "slope_grade", "ground", 0, false, 0, 1);
  if (t.slope_y_m[0] > t.kerb_y_m[0] || t.slope_y_m[1] < t.kerb_y_m[1])
    y.Fail("ground.slope_y_m", "the slopes must begin at or beyond the kerbs");
  return t;
}

sim::Scenario Parse(const YAML::Node& root, const YamlContext& y) {
  sim::Scenario s;
  y.CheckKeys(root, "", {"name", "seed", "duration_s", "frame_rate_hz", "lidar", "camera", "ins", "ego", "objects", "static", "ground"});
  s.name = y.Text(root, "name", "", "", true);
  if (s.name.empty()) y.Fail("name", "must not be empty");
  s.seed = static_cast<uint64_t>(y.Integer(root, "seed", "", 0, false, 0));
  s.duration_s = y.Number(root, "duration_s", "", 5.0, false, 0.1, 600);
  s.frame_rate_hz = y.Number(root, "frame_rate_hz", "", 10.0, false, 1, 50);

  if (const YAML::Node l = y.Map(root, "lidar", "", false); l.IsMap()) {
    y.CheckKeys(l, "lidar", {"model", "range_noise_m", "angle_noise_deg", "dropout", "max_range_m", "mount"});
    s.lidar.model = y.Text(l, "model", "lidar", s.lidar.model);
    const auto& models = sim::ScanPatternModels();
    if (std::find(models.begin(), models.end(), s.lidar.model) == models.end())
      y.Fail("lidar.model", "unknown model '" + s.lidar.model + "' (known: livox_horizon, livox_avia, velodyne_hdl64)");
    s.lidar.range_noise_m = y.Number(l, "range_noise_m", "lidar", s.lidar.range_noise_m, false, 0, 1);
    s.lidar.angle_noise_deg = y.Number(l, "angle_noise_deg", "lidar", s.lidar.angle_noise_deg, false, 0, 2);
    s.lidar.dropout = y.Number(l, "dropout", "lidar", s.lidar.dropout, false, 0, 0.95);
    s.lidar.max_range_m = y.Number(l, "max_range_m", "lidar", s.lidar.max_range_m, false, 1, 1000);
    s.lidar.mount = ParseMount(y, l, "lidar", s.lidar.mount);
  }
  if (const YAML::Node c = y.Map(root, "camera", "", false); c.IsMap()) {
    y.CheckKeys(c, "camera", {"width", "height", "fx", "fy", "cx", "cy", "noise_std", "samples_per_axis", "mount"});
    sim::CameraSpec cam;
    auto& K = cam.intrinsics;
    K.width = static_cast<int>(y.Integer(c, "width", "camera", K.width, false, 16, 8192));
    K.height = static_cast<int>(y.Integer(c, "height", "camera", K.height, false, 16, 8192));
    K.fx = y.Number(c, "fx", "camera", K.fx, false, 1, 1e5);
    K.fy = y.Number(c, "fy", "camera", K.fy, false, 1, 1e5);
    K.cx = y.Number(c, "cx", "camera", K.cx, false, 0, K.width);
    K.cy = y.Number(c, "cy", "camera", K.cy, false, 0, K.height);
    cam.noise_std = y.Number(c, "noise_std", "camera", cam.noise_std, false, 0, 50);
    cam.samples_per_axis = static_cast<int>(y.Integer(c, "samples_per_axis", "camera", cam.samples_per_axis, false, 1, 9));
    if (cam.samples_per_axis % 2 == 0)
      y.Fail("camera.samples_per_axis", "must be odd (the pixel centre is one of the samples), got " + std::to_string(cam.samples_per_axis));
    cam.mount = ParseMount(y, c, "camera", cam.mount);
    s.camera = cam;
  }
  if (const YAML::Node n = y.Map(root, "ins", "", false); n.IsMap()) {
    y.CheckKeys(n, "ins", {"rate_hz", "position_noise_m", "rotation_noise_deg", "gyro_noise_dps", "gyro_bias_dps",
                           "accel_noise_mps2", "accel_bias_mps2"});
    s.ins.rate_hz = y.Number(n, "rate_hz", "ins", s.ins.rate_hz, false, 10, 2000);
    s.ins.position_noise_m = y.Number(n, "position_noise_m", "ins", s.ins.position_noise_m, false, 0, 1);
    s.ins.rotation_noise_deg = y.Number(n, "rotation_noise_deg", "ins", s.ins.rotation_noise_deg, false, 0, 5);
    s.ins.gyro_noise_dps = y.Number(n, "gyro_noise_dps", "ins", s.ins.gyro_noise_dps, false, 0, 10);
    s.ins.gyro_bias_dps = y.Number(n, "gyro_bias_dps", "ins", s.ins.gyro_bias_dps, false, 0, 10);
    s.ins.accel_noise_mps2 = y.Number(n, "accel_noise_mps2", "ins", s.ins.accel_noise_mps2, false, 0, 5);
    s.ins.accel_bias_mps2 = y.Number(n, "accel_bias_mps2", "ins", s.ins.accel_bias_mps2, false, 0, 5);
  }
  if (const YAML::Node e = y.Map(root, "ego", "", false); e.IsMap()) {
    y.CheckKeys(e, "ego", {"start", "speed_mps", "accel_mps2", "yaw_rate_dps"});
    s.ego = ParseMotion(y, e, "ego", true);
  }
  if (const YAML::Node objs = root["objects"]) {
    if (!objs.IsSequence()) y.Fail("objects", "expected a list");
    std::set<int> ids;
    for (size_t i = 0; i < objs.size(); ++i) {
      const std::string p = "objects[" + std::to_string(i) + "]";
      const YAML::Node o = objs[i];
      y.CheckKeys(o, p, {"id", "class", "size", "start", "speed_mps", "accel_mps2", "yaw_rate_dps"});
      sim::ObjectSpec spec;
      spec.id = static_cast<int>(y.Integer(o, "id", p, 0, true, 1, 1000000));
      if (!ids.insert(spec.id).second) y.Fail(Join(p, "id"), "duplicate object id " + std::to_string(spec.id));
      spec.cls = y.Text(o, "class", p, "car");
      if (spec.cls != "car" && spec.cls != "truck" && spec.cls != "cyclist" && spec.cls != "pedestrian")
        y.Fail(Join(p, "class"), "unknown class '" + spec.cls + "' (known: car, truck, cyclist, pedestrian)");
      spec.size = y.Vector3(o, "size", p, spec.size, true);
      for (int k = 0; k < 3; ++k)
        if (spec.size[k] < 0.1 || spec.size[k] > 30) y.Fail(Join(p, "size"), "each size must be within [0.1, 30] m");
      spec.motion = ParseMotion(y, o, p, false);
      s.objects.push_back(spec);
    }
  }
  if (const YAML::Node st = y.Map(root, "static", "", false); st.IsMap()) {
    y.CheckKeys(st, "static", {"random_boxes", "area"});
    s.statics.random_boxes = static_cast<int>(y.Integer(st, "random_boxes", "static", 0, false, 0, 2000));
    const auto a = y.Numbers(st, "area", "static", 4);
    if (!a.empty()) {
      if (a[1] <= a[0] || a[3] <= a[2]) y.Fail("static.area", "expected [xmin, xmax, ymin, ymax] with min < max");
      for (int k = 0; k < 4; ++k) s.statics.area[k] = a[k];
    }
  }
  if (const YAML::Node g = y.Map(root, "ground", "", false); g.IsMap()) s.ground = ParseGround(y, g);
  return s;
}

// Per-unit costs of the simulator, measured with `lidvel simulate` on the demo scenario (40
// frames, 1520×568 camera) on the shared 2-core development machine: 26.9 s and 70 MB with the
// camera, 2.7 s and 14 MB without (960 k lidar shots). Lidar: 14.6 bytes and 2.8 µs a shot;
// camera: 1.6 bytes and 0.7 µs a pixel. Rounded towards the cost, so the estimate is an upper bound.
constexpr double kBytesPerLidarShot = 25;          // x y z intensity t float32, line uint8, label int32
constexpr double kBytesPerPixel = 2;
constexpr double kLidarShotsPerSecond = 3e5;
constexpr double kCameraPixelsPerSecond = 1.4e6;

void CheckCost(const sim::Scenario& s, const YamlContext& y) {
  const SimulationCost c = EstimateSimulationCost(s);
  const std::string figures = fmt::format("{:.0f} frames, {:.3g} lidar points, {:.3g} camera pixels: about {:.3g} GB and {:.2g} h to simulate",
                                          c.frames, c.lidar_points, c.camera_pixels, c.bytes / 1e9, c.seconds / 3600);
  if (c.bytes > kMaxDatasetBytes)
    y.Fail("duration_s", fmt::format("{} (limit {:.0f} GB): shorten duration_s, lower frame_rate_hz or the camera size", figures, kMaxDatasetBytes / 1e9));
  if (c.seconds > kMaxSimulateSeconds)
    y.Fail("duration_s", fmt::format("{} (limit {:.0f} h): shorten duration_s, lower frame_rate_hz or the camera size", figures, kMaxSimulateSeconds / 3600));
}

}  // namespace

SimulationCost EstimateSimulationCost(const sim::Scenario& s) {
  SimulationCost c;
  c.frames = std::round(s.duration_s * s.frame_rate_hz);
  // Shots in a tenth of a second of the model's pattern, scaled to the whole drive.
  std::vector<sim::Shot> shots;
  sim::MakeScanPattern(s.lidar.model, s.frame_rate_hz)->Shots(0.0, 0.1, shots);
  c.lidar_points = static_cast<double>(shots.size()) * 10.0 * s.duration_s;
  if (s.camera) {
    c.camera_pixels = c.frames * s.camera->intrinsics.width * s.camera->intrinsics.height;
    c.seconds += c.camera_pixels / kCameraPixelsPerSecond;
  }
  c.bytes = c.lidar_points * kBytesPerLidarShot + c.camera_pixels * kBytesPerPixel;
  c.seconds += c.lidar_points / kLidarShotsPerSecond;
  return c;
}

sim::Scenario LoadScenario(const std::string& path) {
  const YamlContext y(path);
  sim::Scenario s = Parse(LoadYamlFile(path), y);
  CheckCost(s, y);
  return s;
}

sim::Scenario ParseScenario(const std::string& text, const std::string& name) {
  const YamlContext y(name);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(name, "line " + std::to_string(e.mark.line + 1), "", "YAML syntax error: " + e.msg);
  }
  sim::Scenario s = Parse(root, y);
  CheckCost(s, y);
  return s;
}

}  // namespace lidvel::io

namespace lidvel::io {

namespace {
std::string V3(const Vec3& v) { return fmt::format("[{:.17g}, {:.17g}, {:.17g}]", v.x(), v.y(), v.z()); }
std::string MountYaml(const sim::Mount& m) { return "mount: {xyz: " + V3(m.xyz) + ", rpy_deg: " + V3(m.rpy_deg) + "}"; }
std::string MotionYaml(const sim::Motion& m) {
  return fmt::format("start: {{xyz: {}, yaw_deg: {:.17g}}}, speed_mps: {:.17g}, accel_mps2: {:.17g}, yaw_rate_dps: {:.17g}",
                     V3(m.start_xyz), m.start_yaw_deg, m.speed_mps, m.accel_mps2, m.yaw_rate_dps);
}
}  // namespace

std::string ScenarioToYaml(const sim::Scenario& s) {
  std::string y = fmt::format("name: {}\nseed: {}\nduration_s: {:.17g}\nframe_rate_hz: {:.17g}\n", s.name, s.seed,
                              s.duration_s, s.frame_rate_hz);
  const auto& l = s.lidar;
  y += fmt::format("lidar: {{model: {}, range_noise_m: {:.17g}, angle_noise_deg: {:.17g}, dropout: {:.17g}, "
                   "max_range_m: {:.17g}, {}}}\n",
                   l.model, l.range_noise_m, l.angle_noise_deg, l.dropout, l.max_range_m, MountYaml(l.mount));
  if (s.camera) {
    const auto& K = s.camera->intrinsics;
    y += fmt::format("camera: {{width: {}, height: {}, fx: {:.17g}, fy: {:.17g}, cx: {:.17g}, cy: {:.17g}, "
                     "noise_std: {:.17g}, samples_per_axis: {}, {}}}\n",
                     K.width, K.height, K.fx, K.fy, K.cx, K.cy, s.camera->noise_std, s.camera->samples_per_axis, MountYaml(s.camera->mount));
  }
  y += fmt::format("ins: {{rate_hz: {:.17g}, position_noise_m: {:.17g}, rotation_noise_deg: {:.17g}, gyro_noise_dps: {:.17g}, "
                   "gyro_bias_dps: {:.17g}, accel_noise_mps2: {:.17g}, accel_bias_mps2: {:.17g}}}\n", s.ins.rate_hz,
                   s.ins.position_noise_m, s.ins.rotation_noise_deg, s.ins.gyro_noise_dps, s.ins.gyro_bias_dps,
                   s.ins.accel_noise_mps2, s.ins.accel_bias_mps2);
  y += "ego: {" + MotionYaml(s.ego) + "}\n";
  if (!s.objects.empty()) {
    y += "objects:\n";
    for (const auto& o : s.objects)
      y += fmt::format("  - {{id: {}, class: {}, size: {}, {}}}\n", o.id, o.cls, V3(o.size), MotionYaml(o.motion));
  }
  y += fmt::format("static: {{random_boxes: {}, area: [{:.17g}, {:.17g}, {:.17g}, {:.17g}]}}\n", s.statics.random_boxes,
                   s.statics.area[0], s.statics.area[1], s.statics.area[2], s.statics.area[3]);
  if (!s.ground.flat())
    y += fmt::format("ground: {{kerb_y_m: [{:.17g}, {:.17g}], kerb_height_m: {:.17g}, slope_y_m: [{:.17g}, {:.17g}], slope_grade: {:.17g}}}\n",
                     s.ground.kerb_y_m[0], s.ground.kerb_y_m[1], s.ground.kerb_height_m, s.ground.slope_y_m[0], s.ground.slope_y_m[1],
                     s.ground.slope_grade);
  return y;
}

}  // namespace lidvel::io
