#include "io/kitti_raw.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>
#include <sstream>

#include "common/error.hpp"
#include "io/dataset.hpp"
#include "io/files.hpp"

namespace lidvel::io {

namespace {

std::string ReadText(const fs::path& path, const std::string& where, const std::string& field) {
  CheckRegularFile(path, where, field);
  const std::vector<unsigned char> bytes = ReadBinaryFile(path, field);
  return std::string(bytes.begin(), bytes.end());
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    out.push_back(line);
  }
  while (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

// Whitespace-separated finite numbers; false when a token is not one.
bool Numbers(const std::string& text, std::vector<double>* out) {
  std::istringstream in(text);
  out->clear();
  for (std::string tok; in >> tok;) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end != tok.c_str() + tok.size() || !std::isfinite(x)) return false;
    out->push_back(x);
  }
  return true;
}

Mat3 Orthonormal(const Mat3& R, const std::string& path, const std::string& key) {
  // KITTI prints its matrices with 6–9 significant digits: orthonormal to ~1e-6, re-orthonormalised
  // after that check; a mirror or a matrix far from a rotation is refused.
  const double ortho = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (R.determinant() < 0 || ortho > 1e-3)
    throw InputError(path, "", key, fmt::format("not a rotation (|RᵀR − I| = {:.3g}, determinant {:.6g})", ortho, R.determinant()));
  Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

struct TimeFile {
  std::string path;
  std::vector<int64_t> ns;   // INT64_MIN where a line did not parse
};

TimeFile ReadTimes(const fs::path& path, const std::string& field) {
  TimeFile f{path.string(), {}};
  for (const std::string& line : Lines(ReadText(path, "", field))) {
    int64_t t = 0;
    f.ns.push_back(ParseKittiTime(line, &t) ? t : INT64_MIN);
  }
  return f;
}

std::vector<fs::path> SortedFiles(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Where the date folder's calibration is: beside the drive, else inside it.
fs::path CalibFile(const fs::path& drive, const std::string& name) {
  const fs::path beside = drive.parent_path() / name;
  return fs::exists(beside) ? beside : drive / name;
}

// A KITTI raw drive as a frame stream.
class KittiRawSource : public FrameSource {
 public:
  KittiRawSource(const fs::path& drive, const KittiOptions& options) : drive_(drive) {
    ReadFrames();
    ReadCalibration();
    ReadPoses();
    ReadImages();
    ReadLabels(options);
  }
  size_t size() const override { return bins_.size(); }
  const pipeline::SensorRig& rig() const override { return rig_; }
  const PoseStream& poses() const override { return poses_; }
  double frame_rate_hz() const override { return rate_hz_; }
  int64_t time_origin_ns() const override { return origin_ns_; }
  std::pair<double, double> Span(size_t k) const override { return {Rel(start_.ns[k]), Rel(end_.ns[k])}; }
  const InputBoxes* boxes() const override { return labels_path_.empty() ? nullptr : &boxes_; }

  SourceFrame Load(size_t k, bool with_image) override {
    SourceFrame s;
    s.frame = static_cast<int>(k);
    const std::string path = bins_[k].string();
    const std::string where = "frame " + std::to_string(k);
    s.where = path + ": " + where;
    for (const TimeFile* f : {&start_, &fwd_, &end_})
      if (f->ns[k] == INT64_MIN) throw InputError(f->path, "line " + std::to_string(k + 1), "timestamp", "not a time 'YYYY-MM-DD HH:MM:SS.fffffffff'");
    if (!(start_.ns[k] <= fwd_.ns[k] && fwd_.ns[k] <= end_.ns[k] && start_.ns[k] < end_.ns[k]))
      throw InputError(path, where, "timestamp", "the turn's start, forward and end times are not in order");
    s.t0 = Rel(start_.ns[k]);
    s.t1 = Rel(end_.ns[k]);
    LoadBin(path, where, s);
    if (!spin_decided_) {
      spin_clockwise_ = SpinsClockwise(s.cloud.xyz, &spin_steps_, &spin_agreeing_);
      spin_decided_ = true;
    }
    s.cloud.t = KittiPointTimes(s.cloud.xyz, s.t0, Rel(fwd_.ns[k]), s.t1, spin_clockwise_);
    if (with_image && rig_.camera && k < images_.size()) LoadImage(k, s);
    return s;
  }

  nlohmann::ordered_json Describe() const override {
    nlohmann::ordered_json j = {{"kind", "kitti_raw"}, {"drive", fs::absolute(drive_).string()}, {"calibration", calib_paths_}};
    j["point_time"] = {{"source", "azimuth (an approximation, docs/kitti.md)"},
                       {"spin", spin_clockwise_ ? "clockwise" : "counter-clockwise"},
                       {"azimuth_steps", spin_steps_}, {"agreeing_steps", spin_agreeing_}};
    j["oxts"] = {{"records", oxts_used_}, {"skipped", oxts_skipped_}};
    j["points_dropped_not_finite"] = dropped_points_;
    j["camera"] = rig_.camera.has_value();
    if (!labels_path_.empty())
      j["labels"] = {{"file", fs::absolute(labels_path_).string()}, {"frames", boxes_.boxes.size()}, {"bad_frames", boxes_.bad_frames.size()}};
    return j;
  }

 private:
  double Rel(int64_t ns) const { return ns == INT64_MIN ? 0.0 : static_cast<double>(ns - origin_ns_) * 1e-9; }

  void ReadFrames() {
    const fs::path velo = drive_ / "velodyne_points";
    bins_ = SortedFiles(velo / "data", ".bin");
    if (bins_.empty()) throw InputError((velo / "data").string(), "", "", "no .bin files");
    start_ = ReadTimes(velo / "timestamps_start.txt", "timestamps_start");
    fwd_ = ReadTimes(velo / "timestamps.txt", "timestamps");
    end_ = ReadTimes(velo / "timestamps_end.txt", "timestamps_end");
    for (const TimeFile* f : {&start_, &fwd_, &end_})
      if (f->ns.size() != bins_.size())
        throw InputError(f->path, "", "", fmt::format("{} lines for {} velodyne files", f->ns.size(), bins_.size()));
    std::vector<int64_t> starts;
    for (int64_t t : start_.ns)
      if (t != INT64_MIN) starts.push_back(t);
    if (starts.empty()) throw InputError(start_.path, "", "timestamp", "no line is a time");
    for (size_t i = 1; i < starts.size(); ++i)
      if (starts[i] <= starts[i - 1]) throw InputError(start_.path, "line " + std::to_string(i + 1), "timestamp", "times are not increasing");
    origin_ns_ = starts.front();
    // The frame rate: the median spacing of the turn starts (10 Hz for KITTI's HDL-64E).
    std::vector<double> d;
    for (size_t i = 1; i < starts.size(); ++i) d.push_back(static_cast<double>(starts[i] - starts[i - 1]) * 1e-9);
    if (d.empty())
      d.push_back(end_.ns[0] != INT64_MIN && end_.ns[0] > starts[0] ? static_cast<double>(end_.ns[0] - starts[0]) * 1e-9 : 0.1);
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    rate_hz_ = 1.0 / d[d.size() / 2];
  }

  void ReadCalibration() {
    const KittiCalib imu(CalibFile(drive_, "calib_imu_to_velo.txt").string());
    const KittiCalib velo(CalibFile(drive_, "calib_velo_to_cam.txt").string());
    calib_paths_ = {fs::absolute(imu.path()).string(), fs::absolute(velo.path()).string()};
    const Iso3 T_velo_imu = imu.RigidRT("R", "T");
    const Iso3 T_cam0_velo = velo.RigidRT("R", "T");
    rig_.T_B_L = T_velo_imu.inverse();
    const fs::path cam_path = CalibFile(drive_, "calib_cam_to_cam.txt");
    T_velo_rect_ = T_cam0_velo.inverse();
    if (!fs::exists(cam_path)) return;
    const KittiCalib cam(cam_path.string());
    calib_paths_.push_back(fs::absolute(cam.path()).string());
    const std::vector<double> r = cam.Values("R_rect_00", 9), P = cam.Values("P_rect_02", 12), S = cam.Values("S_rect_02", 2);
    const Mat3 R_rect = Orthonormal(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()), cam.path(), "R_rect_00");
    const Iso3 T_rect0_velo = MakePose(Vec3::Zero(), R_rect) * T_cam0_velo;
    T_velo_rect_ = T_rect0_velo.inverse();
    // P_rect_02 = K [I | t]: camera 2's rectified frame is rectified camera 0 shifted by t = K⁻¹ p₄.
    const double fx = P[0], fy = P[5], cx = P[2], cy = P[6];
    if (!(fx > 0 && fy > 0) || S[0] < 1 || S[1] < 1 || S[0] > 100000 || S[1] > 100000)
      throw InputError(cam.path(), "", "P_rect_02", "focal lengths must be positive and S_rect_02 a size in pixels");
    const double tz = P[11], ty = (P[7] - cy * tz) / fy, tx = (P[3] - P[1] * ty - cx * tz) / fx;
    const Iso3 T_c2_velo = MakePose(Vec3(tx, ty, tz), Mat3::Identity()) * T_rect0_velo;
    rig_.T_B_C = rig_.T_B_L * T_c2_velo.inverse();
    CameraIntrinsics K;
    K.width = static_cast<int>(std::lround(S[0]));
    K.height = static_cast<int>(std::lround(S[1]));
    K.fx = fx;
    K.fy = fy;
    K.cx = cx;
    K.cy = cy;
    camera_ = K;
  }

  void ReadPoses() {
    const fs::path oxts = drive_ / "oxts";
    const TimeFile times = ReadTimes(oxts / "timestamps.txt", "oxts timestamps");
    const std::vector<fs::path> files = SortedFiles(oxts / "data", ".txt");
    if (files.size() != times.ns.size())
      throw InputError(times.path, "", "", fmt::format("{} lines for {} oxts files", times.ns.size(), files.size()));
    // A record that does not parse, or whose time is not after the previous one, is skipped
    // (counted): the poses interpolate across it.
    std::vector<OxtsRecord> rec;
    std::vector<double> t;
    for (size_t i = 0; i < files.size(); ++i) {
      try {
        if (times.ns[i] == INT64_MIN) throw InputError(times.path, "line " + std::to_string(i + 1), "timestamp", "not a time");
        const double ti = Rel(times.ns[i]);
        if (!t.empty() && !(ti > t.back())) throw InputError(times.path, "line " + std::to_string(i + 1), "timestamp", "not after the previous");
        rec.push_back(ParseOxts(ReadText(files[i], "", "oxts"), files[i].string()));
        t.push_back(ti);
      } catch (const InputError& e) {
        spdlog::warn("oxts record {} skipped: {}", i, e.what());
        ++oxts_skipped_;
      }
    }
    if (rec.empty()) throw InputError((oxts / "data").string(), "", "oxts", "no readable oxts record");
    oxts_used_ = static_cast<int>(rec.size());
    const std::vector<Iso3> T = OxtsToPoses(rec);
    // The OXTS samples sit at the forward times, mid-turn: the first turn starts and the last ends
    // half a period outside them. Both ends are extended by the records' own velocities.
    const double ext = 0.6 / rate_hz_;
    const auto moved = [&](size_t i, double dt) {
      return T[i] * MakePose(rec[i].v_body * dt, ExpSO3(rec[i].w_body * dt));
    };
    std::vector<StampedPose> samples;
    samples.push_back({t.front() - ext, moved(0, -ext)});
    for (size_t i = 0; i < T.size(); ++i) samples.push_back({t[i], T[i]});
    samples.push_back({t.back() + ext, moved(T.size() - 1, ext)});
    poses_ = PoseStream(std::move(samples));
  }

  void ReadImages() {
    const fs::path dir = drive_ / "image_02";
    if (!camera_ || !fs::is_directory(dir / "data")) return;
    images_ = SortedFiles(dir / "data", ".png");
    image_times_ = ReadTimes(dir / "timestamps.txt", "image timestamps");
    if (image_times_.ns.size() != images_.size())
      throw InputError(image_times_.path, "", "", fmt::format("{} lines for {} images", image_times_.ns.size(), images_.size()));
    rig_.camera = camera_;
  }

  void ReadLabels(const KittiOptions& options) {
    fs::path path = options.labels;
    if (path.empty() && fs::exists(drive_ / "label_02.txt")) path = drive_ / "label_02.txt";
    if (path.empty()) return;
    labels_path_ = path.string();
    const KittiLabels l = ParseKittiTrackingLabels(ReadText(path, "", "labels"), labels_path_, T_velo_rect_);
    boxes_.boxes = l.boxes;
    boxes_.boxes_2d = l.boxes_2d;
    boxes_.bad_frames = l.bad_frames;
  }

  void LoadBin(const std::string& path, const std::string& where, SourceFrame& s) {
    CheckRegularFile(path, where, "velodyne");
    const std::vector<unsigned char> bytes = ReadBinaryFile(path, "velodyne");
    if (bytes.empty() || bytes.size() % 16 != 0)
      throw InputError(path, where, "velodyne", fmt::format("{} bytes: not a whole number of points (float32 x y z reflectance, 16 bytes)", bytes.size()));
    const size_t n = bytes.size() / 16;
    s.cloud.reserve(n);
    for (size_t i = 0; i < n; ++i) {
      float v[4];
      std::memcpy(v, bytes.data() + 16 * i, sizeof v);
      if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]) || !std::isfinite(v[3])) {
        ++dropped_points_;
        continue;
      }
      KeepPoint(s.cloud, s.index, static_cast<uint32_t>(i), Vec3(v[0], v[1], v[2]), v[3], 0.0, 0);
    }
    if (s.cloud.empty()) throw InputError(path, where, "velodyne", "no finite point");
  }

  void LoadImage(size_t k, SourceFrame& s) {
    // A missing or unreadable image costs the frame its camera only (warned).
    try {
      if (image_times_.ns[k] == INT64_MIN)
        throw InputError(image_times_.path, "line " + std::to_string(k + 1), "timestamp", "not a time");
      s.image = ReadImageFile(images_[k].string(), "frame " + std::to_string(k), &*camera_);
      s.image_t = Rel(image_times_.ns[k]);
    } catch (const InputError& e) {
      spdlog::warn("frame {}: camera image not used: {}", k, e.what());
      s.image = cv::Mat();
    }
  }

  fs::path drive_;
  std::vector<fs::path> bins_, images_;
  TimeFile start_, fwd_, end_, image_times_;
  int64_t origin_ns_ = 0;
  double rate_hz_ = 10;
  pipeline::SensorRig rig_;
  std::optional<CameraIntrinsics> camera_;
  Iso3 T_velo_rect_ = Iso3::Identity();
  PoseStream poses_;
  std::vector<std::string> calib_paths_;
  int oxts_used_ = 0, oxts_skipped_ = 0;
  long dropped_points_ = 0;
  bool spin_decided_ = false, spin_clockwise_ = true;
  long spin_steps_ = 0, spin_agreeing_ = 0;
  std::string labels_path_;
  InputBoxes boxes_;
};

}  // namespace

bool IsKittiDrive(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(fs::path(path) / "velodyne_points" / "data", ec);
}

std::unique_ptr<FrameSource> OpenKittiRaw(const std::string& drive, const KittiOptions& options) {
  return std::make_unique<KittiRawSource>(drive, options);
}

bool ParseKittiTime(const std::string& text, int64_t* ns) {
  int Y, M, D, h, m, sec, used = 0;
  if (std::sscanf(text.c_str(), "%4d-%2d-%2d %2d:%2d:%2d%n", &Y, &M, &D, &h, &m, &sec, &used) != 6) return false;
  if (M < 1 || M > 12 || D < 1 || D > 31 || h > 23 || m > 59 || sec > 60 || Y < 1970 || Y > 2200) return false;
  int64_t frac = 0;
  size_t i = static_cast<size_t>(used);
  if (i < text.size()) {
    if (text[i] != '.') return false;
    int digits = 0;
    for (++i; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i, ++digits)
      if (digits < 9) frac = 10 * frac + (text[i] - '0');
    if (digits == 0 || i != text.size()) return false;
    for (; digits < 9; ++digits) frac *= 10;
  }
  std::tm tm{};
  tm.tm_year = Y - 1900;
  tm.tm_mon = M - 1;
  tm.tm_mday = D;
  tm.tm_hour = h;
  tm.tm_min = m;
  tm.tm_sec = sec;
  *ns = static_cast<int64_t>(timegm(&tm)) * 1000000000 + frac;
  return true;
}

OxtsRecord ParseOxts(const std::string& text, const std::string& path) {
  std::vector<double> v;
  if (!Numbers(text, &v)) throw InputError(path, "", "oxts", "a value is not a finite number");
  if (v.size() != 30) throw InputError(path, "", "oxts", fmt::format("{} numbers, the OXTS record has 30", v.size()));
  if (std::abs(v[0]) > 90 || std::abs(v[1]) > 180) throw InputError(path, "", "lat", "latitude or longitude out of range");
  OxtsRecord r;
  r.lat = v[0];
  r.lon = v[1];
  r.alt = v[2];
  r.roll = v[3];
  r.pitch = v[4];
  r.yaw = v[5];
  r.v_body = Vec3(v[8], v[9], v[10]);
  r.w_body = Vec3(v[20], v[21], v[22]);
  return r;
}

std::vector<Iso3> OxtsToPoses(const std::vector<OxtsRecord>& records) {
  constexpr double kEarthRadius = 6378137.0;
  std::vector<Iso3> out;
  if (records.empty()) return out;
  const double scale = std::cos(records.front().lat * M_PI / 180.0);
  Iso3 T0_inv = Iso3::Identity();
  for (size_t i = 0; i < records.size(); ++i) {
    const OxtsRecord& r = records[i];
    const Vec3 t(scale * r.lon * M_PI * kEarthRadius / 180.0, scale * kEarthRadius * std::log(std::tan((90.0 + r.lat) * M_PI / 360.0)), r.alt);
    const Mat3 R = (Eigen::AngleAxisd(r.yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(r.pitch, Vec3::UnitY()) *
                    Eigen::AngleAxisd(r.roll, Vec3::UnitX())).toRotationMatrix();
    const Iso3 T = MakePose(t, R);
    if (i == 0) T0_inv = T.inverse();
    out.push_back(T0_inv * T);
  }
  return out;
}

KittiCalib::KittiCalib(const std::string& path) : path_(path) {
  for (const std::string& line : Lines(ReadText(path, "", "calibration"))) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    lines_[line.substr(0, colon)] = line.substr(colon + 1);
  }
}

std::vector<double> KittiCalib::Values(const std::string& key, size_t n) const {
  const auto it = lines_.find(key);
  if (it == lines_.end()) throw InputError(path_, "", key, "missing");
  std::vector<double> v;
  if (!Numbers(it->second, &v)) throw InputError(path_, "", key, "a value is not a finite number");
  if (v.size() != n) throw InputError(path_, "", key, fmt::format("{} numbers, expected {}", v.size(), n));
  return v;
}

Iso3 KittiCalib::RigidRT(const std::string& key_r, const std::string& key_t) const {
  const std::vector<double> r = Values(key_r, 9), t = Values(key_t, 3);
  const Mat3 R = Orthonormal(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()), path_, key_r);
  return MakePose(Vec3(t[0], t[1], t[2]), R);
}

std::vector<double> KittiPointTimes(const std::vector<Vec3>& xyz, double t_start, double t_fwd, double t_end, bool clockwise) {
  // az(t) = az_start − s ω (t − t_start), ω = 2π / T, s = +1 clockwise; az(t_fwd) = 0.
  const double T = t_end - t_start, s = clockwise ? 1.0 : -1.0;
  const double az_start = s * 2 * M_PI * (t_fwd - t_start) / T;
  std::vector<double> t(xyz.size());
  for (size_t i = 0; i < xyz.size(); ++i) {
    double u = std::fmod(s * (az_start - std::atan2(xyz[i].y(), xyz[i].x())), 2 * M_PI);
    if (u < 0) u += 2 * M_PI;
    t[i] = std::clamp(u / (2 * M_PI) * T, 0.0, T);
  }
  return t;
}

bool SpinsClockwise(const std::vector<Vec3>& xyz, long* steps, long* agreeing) {
  long neg = 0, pos = 0;
  constexpr double kMaxStep = 2.0 * M_PI / 180.0;
  for (size_t i = 1; i < xyz.size(); ++i) {
    const double d = WrapAngle(std::atan2(xyz[i].y(), xyz[i].x()) - std::atan2(xyz[i - 1].y(), xyz[i - 1].x()));
    if (std::abs(d) >= kMaxStep || d == 0) continue;
    (d < 0 ? neg : pos) += 1;
  }
  if (steps) *steps = neg + pos;
  if (agreeing) *agreeing = std::max(neg, pos);
  return neg >= pos;   // azimuth (left positive) falling with time: clockwise seen from above
}

KittiLabels ParseKittiTrackingLabels(const std::string& text, const std::string& path, const Iso3& T_velo_rect) {
  KittiLabels out;
  const std::vector<std::string> lines = Lines(text);
  for (size_t n = 0; n < lines.size(); ++n) {
    if (lines[n].empty()) continue;
    std::istringstream in(lines[n]);
    std::vector<std::string> tok;
    for (std::string t; in >> t;) tok.push_back(t);
    const std::string where = "line " + std::to_string(n + 1);
    char* end = nullptr;
    const long frame = tok.empty() ? -1 : std::strtol(tok[0].c_str(), &end, 10);
    if (tok.empty() || end != tok[0].c_str() + tok[0].size() || frame < 0 || frame > 100000000)
      throw InputError(path, where, "frame", "not a frame number");
    const int f = static_cast<int>(frame);
    if (tok.size() < 3 || tok[2] == "DontCare") continue;
    std::vector<double> v;
    std::string rest;
    for (size_t i = 3; i < tok.size(); ++i) rest += tok[i] + " ";
    const std::string type = tok[2];
    std::string cls = type == "Pedestrian" || type == "Person_sitting" ? "pedestrian"
                      : type == "Cyclist"                               ? "cyclist"
                      : type == "Truck"                                 ? "truck"
                                                                        : "car";
    // truncated occluded alpha | x1 y1 x2 y2 | h w l | x y z | ry [score]
    if (!Numbers(rest, &v) || (v.size() != 14 && v.size() != 15) || !(v[7] > 0 && v[8] > 0 && v[9] > 0) || !(v[5] >= v[3] && v[6] >= v[4])) {
      out.bad_frames[f] = fmt::format("{}: {}: a tracking label row needs 17 or 18 fields with positive h w l and an ordered 2D box", path, where);
      continue;
    }
    const double h = v[7], w = v[8], l = v[9], ry = v[13];
    const Vec3 bottom(v[10], v[11], v[12]);
    // Camera coordinates: y down; the box's length runs along (cos ry, 0, −sin ry), its width along
    // (sin ry, 0, cos ry).
    const Vec3 along(std::cos(ry), 0, -std::sin(ry)), across(std::sin(ry), 0, std::cos(ry)), up(0, -1, 0);
    detect::CornerBox cb;
    cb.cls = cls;
    cb.score = v.size() == 15 ? v[14] : 1.0;
    // Edge 0→1 runs along the heading, so the corners give the label's heading, not its reverse.
    const double sx[4] = {-0.5, 0.5, 0.5, -0.5}, sy[4] = {0.5, 0.5, -0.5, -0.5};
    for (int i = 0; i < 4; ++i) {
      const Vec3 c = bottom + sx[i] * l * along + sy[i] * w * across;
      cb.corners[static_cast<size_t>(i)] = T_velo_rect * c;
      cb.corners[static_cast<size_t>(i + 4)] = T_velo_rect * (c + h * up);
    }
    out.boxes[f].push_back(cb);
    if (!(v[5] > v[3] && v[6] > v[4])) continue;   // no 2D box (an object outside the image)
    detect::Box2D b;
    b.x1 = v[3];
    b.y1 = v[4];
    b.x2 = v[5];
    b.y2 = v[6];
    b.cls = cls;
    b.score = cb.score;
    out.boxes_2d[f].push_back(b);
  }
  // A frame with one bad row loses all its boxes (the run skips it), not just that row.
  for (const auto& [f, why] : out.bad_frames) {
    out.boxes.erase(f);
    out.boxes_2d.erase(f);
  }
  return out;
}

}  // namespace lidvel::io
