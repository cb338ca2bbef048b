#pragma once
// Counter-based random numbers: every draw is a pure function of (seed, stream, index), so
// parallel loops give byte-identical results whatever the thread schedule, and adding a draw in
// one place does not shift every draw after it.
#include <cmath>
#include <cstdint>
#include <numbers>

namespace lidvel {

constexpr uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

class CounterRng {
 public:
  constexpr CounterRng(uint64_t seed, uint64_t stream) : key_(SplitMix64(seed ^ SplitMix64(stream))) {}

  uint64_t Bits(uint64_t index, uint64_t lane = 0) const {
    return SplitMix64(key_ ^ SplitMix64(index * 0x632BE59BD9B4E019ull + lane));
  }
  // Uniform in (0, 1): never exactly 0 so that log() below is finite.
  double Uniform(uint64_t index, uint64_t lane = 0) const {
    return (static_cast<double>(Bits(index, lane) >> 11) + 0.5) * 0x1.0p-53;
  }
  double Uniform(uint64_t index, uint64_t lane, double lo, double hi) const {
    return lo + (hi - lo) * Uniform(index, lane);
  }
  // Standard normal by Box–Muller from two independent lanes.
  double Normal(uint64_t index, uint64_t lane = 0) const {
    const double u1 = Uniform(index, 2 * lane), u2 = Uniform(index, 2 * lane + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  uint64_t key_;
};

}  // namespace lidvel
