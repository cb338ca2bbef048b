// The result recording's messages, built from a frame's result (io/result_messages.hpp).
#include "io/result_messages.hpp"

#include <cmath>
#include <cstring>
#include <fmt/format.h>

namespace lidvel::io {

namespace {

constexpr double kArrowSeconds = 1.0;
enum : uint8_t { kInt32 = 5, kFloat32 = 7, kFloat64 = 8 };   // sensor_msgs/PointField datatypes

int ClassId(const std::string& cls) {
  if (cls == "car") return 0;
  if (cls == "truck") return 1;
  if (cls == "cyclist") return 2;
  if (cls == "pedestrian") return 3;
  return -1;
}

// Packed little-endian fields, filled column by column.
class CloudBuilder {
 public:
  CloudBuilder(size_t n, const std::vector<std::pair<std::string, uint8_t>>& fields) {
    c_.width = static_cast<uint32_t>(n);
    for (const auto& [name, type] : fields) {
      c_.fields.push_back({name, c_.point_step, type, 1});
      c_.point_step += type == kFloat64 ? 8 : 4;
    }
    c_.data.assign(static_cast<size_t>(c_.point_step) * n, 0);
  }
  template <class T>
  void Set(size_t field, size_t i, T v) {
    std::memcpy(c_.data.data() + i * c_.point_step + c_.fields[field].offset, &v, sizeof(T));
  }
  OutCloud Take() { return std::move(c_); }

 private:
  OutCloud c_;
};

// The corrected cloud: x y z intensity t track.
OutCloud CorrectedCloud(const pipeline::FrameResult& r) {
  const PointCloud& c = r.corrected_world;
  CloudBuilder b(c.size(), {{"x", kFloat32}, {"y", kFloat32}, {"z", kFloat32}, {"intensity", kFloat32}, {"t", kFloat32}, {"track", kInt32}});
  for (size_t i = 0; i < c.size(); ++i) {
    for (int a = 0; a < 3; ++a) b.Set(a, i, static_cast<float>(c.xyz[i][a]));
    b.Set(3, i, c.intensity[i]);
    b.Set(4, i, static_cast<float>(c.t[i]));
    b.Set(5, i, static_cast<int32_t>(r.point_track[i]));
  }
  return b.Take();
}

// The ego-undistorted cloud: x y z intensity t.
OutCloud EgoCloud(const PointCloud& ego_world) {
  CloudBuilder b(ego_world.size(), {{"x", kFloat32}, {"y", kFloat32}, {"z", kFloat32}, {"intensity", kFloat32}, {"t", kFloat32}});
  for (size_t i = 0; i < ego_world.size(); ++i) {
    for (int a = 0; a < 3; ++a) b.Set(a, i, static_cast<float>(ego_world.xyz[i][a]));
    b.Set(3, i, ego_world.intensity[i]);
    b.Set(4, i, static_cast<float>(ego_world.t[i]));
  }
  return b.Take();
}

// The tracks as a table: one row a track, the fields of TrackFieldNames().
OutCloud TracksTable(const std::vector<pipeline::TrackReport>& tracks) {
  std::vector<std::pair<std::string, uint8_t>> fields;
  for (const std::string& n : TrackFieldNames()) fields.emplace_back(n, kFloat64);
  CloudBuilder b(tracks.size(), fields);
  for (size_t k = 0; k < tracks.size(); ++k) {
    const pipeline::TrackReport& t = tracks[k];
    const Vec3& p = t.box.bottom_center;
    const Mat3& C = t.velocity_covariance;
    const double values[] = {static_cast<double>(t.track_id), static_cast<double>(ClassId(t.cls)), p.x(), p.y(), p.z(), t.box.yaw,
                             t.box.l, t.box.w, t.box.h, t.velocity.x(), t.velocity.y(), t.velocity.z(), C(0, 0), C(0, 1), C(0, 2),
                             C(1, 1), C(1, 2), C(2, 2), t.corrected ? 1.0 : 0.0};
    for (size_t f = 0; f < fields.size(); ++f) b.Set(f, k, values[f]);
  }
  return b.Take();
}

// A track's three markers: its box, its velocity arrow and its text (id, class, speed).
void AddTrackMarkers(const pipeline::TrackReport& t, std::vector<OutMarker>& markers) {
  OutMarker box;
  box.ns = "lidvel";
  box.id = 3 * t.track_id;
  box.type = OutMarker::kCube;
  const Vec3 centre = t.box.center();
  box.position = centre;
  box.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(t.box.yaw, Vec3::UnitZ()));
  box.scale = Vec3(std::max(t.box.l, 0.01), std::max(t.box.w, 0.01), std::max(t.box.h, 0.01));
  box.rgba = {t.corrected ? 1.0f : 0.3f, t.corrected ? 0.4f : 0.8f, 0.2f, 0.4f};
  markers.push_back(box);

  OutMarker arrow = box;
  arrow.id = 3 * t.track_id + 1;
  arrow.type = OutMarker::kArrow;
  arrow.position = Vec3::Zero();
  arrow.orientation = Eigen::Quaterniond::Identity();
  arrow.points = {centre, centre + kArrowSeconds * t.velocity};
  arrow.scale = Vec3(0.15, 0.3, 0.3);   // shaft diameter, head diameter, head length
  arrow.rgba[3] = 1.0f;
  markers.push_back(arrow);

  OutMarker text = box;
  text.id = 3 * t.track_id + 2;
  text.type = OutMarker::kText;
  text.position.z() = t.box.bottom_center.z() + t.box.h + 0.5;
  text.scale = Vec3(0, 0, 0.8);   // text height, m
  text.rgba = {1.0f, 1.0f, 1.0f, 1.0f};
  text.text = fmt::format("{} {} {:.1f} m/s", t.track_id, t.cls, t.velocity.norm());
  markers.push_back(text);
}

}  // namespace

const std::vector<std::string>& TrackFieldNames() {
  static const std::vector<std::string> names = {"track_id", "class_id", "x", "y", "z", "yaw", "l", "w", "h", "vx", "vy", "vz",
                                                 "cxx", "cxy", "cxz", "cyy", "cyz", "czz", "corrected"};
  return names;
}

ResultMessages BuildResultMessages(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B, int64_t origin_ns,
                                   const std::string& world, const std::string& base) {
  ResultMessages m;
  m.stamp_ns = origin_ns + std::llround(r.t_ref * 1e9);
  m.seq = static_cast<uint32_t>(r.frame);
  m.world = world;
  m.base = base;
  m.T_W_B = T_W_B;
  m.corrected = CorrectedCloud(r);
  m.ego = EgoCloud(ego_world);
  m.tracks = TracksTable(r.tracks);
  // DELETEALL first, so that the markers of tracks gone since the last frame vanish.
  OutMarker clear;
  clear.ns = "lidvel";
  clear.action = OutMarker::kDeleteAll;
  m.markers.push_back(clear);
  for (const pipeline::TrackReport& t : r.tracks) AddTrackMarkers(t, m.markers);
  return m;
}

}  // namespace lidvel::io
