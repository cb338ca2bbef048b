#pragma once
// Lidar scan patterns: which direction (lidar frame) each laser fires at which time.
// Livox publishes its patterns only as tables, so the oscillating models here are assumptions
// with the published figures (rate, field of view, line count, density), documented in the README.
#include <memory>
#include <string>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::sim {

struct Shot {
  double t = 0;          // absolute time, s
  double azimuth = 0;    // rad, left positive (REP-103)
  double elevation = 0;  // rad, up positive
  uint8_t line = 0;
  uint64_t index = 0;    // global shot counter: keys the per-shot random draws
};

Vec3 DirectionFromAngles(double azimuth, double elevation);

class ScanPattern {
 public:
  virtual ~ScanPattern() = default;
  virtual void Shots(double t_begin, double t_end, std::vector<Shot>& out) const = 0;
  virtual int line_count() const = 0;
};

// livox_horizon: 6 lasers fired round-robin every 4.167 µs (240,000 points/s). The 6-beam column
// sweeps back and forth across 81.7° at 80 Hz (16 passes per 100 ms frame) while each laser also
// oscillates up and down within its sixth of the 25.1° vertical field at 17.3 Hz — a rate
// incommensurate with the frame rate, so the pattern drifts from frame to frame and every
// direction is revisited several times per frame at widely different times. The vertical
// mapping e = E/2 (0.75u + 0.25u³) makes the central band twice as dense as the sides.
// velodyne_hdl64: 64 lasers from +2° to −24.8°, 360° clockwise at the frame rate starting
// behind the sensor, 2083 columns per turn; time follows azimuth.
// livox_avia: a Risley-prism rosette of 70.4° diameter, 6 lasers, 240,000 points/s.
std::unique_ptr<ScanPattern> MakeScanPattern(const std::string& model, double frame_rate_hz);
const std::vector<std::string>& ScanPatternModels();

}  // namespace lidvel::sim
