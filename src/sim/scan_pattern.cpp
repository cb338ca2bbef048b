#include "sim/scan_pattern.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lidvel::sim {

namespace {

constexpr double kPi = std::numbers::pi;

// Triangle wave of period 1 in [-1, 1], starting at -1.
double Triangle(double x) {
  const double f = x - std::floor(x);
  return f < 0.5 ? -1.0 + 4.0 * f : 3.0 - 4.0 * f;
}

// Shot indices n with n / rate in [t_begin, t_end).
void IndexRange(double t_begin, double t_end, double rate, int64_t& n0, int64_t& n1) {
  n0 = static_cast<int64_t>(std::ceil(t_begin * rate - 1e-6));
  n1 = static_cast<int64_t>(std::ceil(t_end * rate - 1e-6));
}

class LivoxHorizon final : public ScanPattern {
 public:
  static constexpr double kShotRate = 240000.0;
  static constexpr int kLasers = 6;
  static constexpr double kFovH = 81.7 * kDegToRad, kFovV = 25.1 * kDegToRad;
  static constexpr double kSweepHz = 40.0;     // one period = two horizontal passes
  static constexpr double kVerticalHz = 17.3;

  void Shots(double t_begin, double t_end, std::vector<Shot>& out) const override {
    int64_t n0, n1;
    IndexRange(t_begin, t_end, kShotRate, n0, n1);
    out.clear();
    out.reserve(static_cast<size_t>(n1 - n0));
    for (int64_t n = n0; n < n1; ++n) {
      const double t = static_cast<double>(n) / kShotRate;
      const int j = static_cast<int>(n % kLasers);
      Shot s;
      s.t = t;
      s.line = static_cast<uint8_t>(j);
      s.index = static_cast<uint64_t>(n);
      s.azimuth = 0.5 * kFovH * Triangle(kSweepHz * t + 0.13) + (j - 2.5) * 0.05 * kDegToRad;
      const double u = -1.0 + (2.0 * j + 1.0 + 0.98 * Triangle(kVerticalHz * t + 0.37 * j)) / kLasers;
      s.elevation = 0.5 * kFovV * (0.75 * u + 0.25 * u * u * u);
      out.push_back(s);
    }
  }
  int line_count() const override { return kLasers; }
};

class LivoxAvia final : public ScanPattern {
 public:
  static constexpr double kShotRate = 240000.0;
  static constexpr int kLasers = 6;
  static constexpr double kRadius = 0.5 * 70.4 * kDegToRad;
  static constexpr double kF1 = 97.3, kF2 = -131.9;  // the two prisms, opposite senses

  void Shots(double t_begin, double t_end, std::vector<Shot>& out) const override {
    int64_t n0, n1;
    IndexRange(t_begin, t_end, kShotRate, n0, n1);
    out.clear();
    for (int64_t n = n0; n < n1; ++n) {
      const double t = static_cast<double>(n) / kShotRate;
      const int j = static_cast<int>(n % kLasers);
      const double a1 = 2 * kPi * kF1 * t, a2 = 2 * kPi * kF2 * t + j * 2 * kPi / kLasers;
      Shot s;
      s.t = t;
      s.line = static_cast<uint8_t>(j);
      s.index = static_cast<uint64_t>(n);
      s.azimuth = 0.5 * kRadius * (std::cos(a1) + std::cos(a2));
      s.elevation = 0.5 * kRadius * (std::sin(a1) + std::sin(a2));
      out.push_back(s);
    }
  }
  int line_count() const override { return kLasers; }
};

class VelodyneHdl64 final : public ScanPattern {
 public:
  static constexpr int kLasers = 64, kColumns = 2083;
  explicit VelodyneHdl64(double rotation_hz) : rotation_hz_(rotation_hz) {}

  void Shots(double t_begin, double t_end, std::vector<Shot>& out) const override {
    const double column_rate = rotation_hz_ * kColumns;
    int64_t c0, c1;
    IndexRange(t_begin, t_end, column_rate, c0, c1);
    out.clear();
    out.reserve(static_cast<size_t>((c1 - c0) * kLasers));
    for (int64_t c = c0; c < c1; ++c) {
      const double tc = static_cast<double>(c) / column_rate;
      const double turn = static_cast<double>(c % kColumns) / kColumns;
      for (int j = 0; j < kLasers; ++j) {
        Shot s;
        s.t = tc + j * (1.0 / column_rate) / (kLasers + 1);
        s.line = static_cast<uint8_t>(j);
        s.index = static_cast<uint64_t>(c * kLasers + j);
        s.azimuth = kPi - 2 * kPi * turn;  // clockwise seen from above, from behind
        s.elevation = (2.0 - 26.8 * j / (kLasers - 1)) * kDegToRad;
        out.push_back(s);
      }
    }
  }
  int line_count() const override { return kLasers; }

 private:
  double rotation_hz_;
};

}  // namespace

Vec3 DirectionFromAngles(double az, double el) {
  return Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
}

const std::vector<std::string>& ScanPatternModels() {
  static const std::vector<std::string> models = {"livox_horizon", "livox_avia", "velodyne_hdl64"};
  return models;
}

std::unique_ptr<ScanPattern> MakeScanPattern(const std::string& model, double frame_rate_hz) {
  if (model == "livox_horizon") return std::make_unique<LivoxHorizon>();
  if (model == "livox_avia") return std::make_unique<LivoxAvia>();
  if (model == "velodyne_hdl64") return std::make_unique<VelodyneHdl64>(frame_rate_hz);
  throw std::invalid_argument("unknown lidar model '" + model +
                              "' (known: livox_horizon, livox_avia, velodyne_hdl64)");
}

}  // namespace lidvel::sim
