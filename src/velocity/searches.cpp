#include "velocity/searches.hpp"

#include <algorithm>

#include <Eigen/Eigenvalues>

#include "geometry/mahalanobis.hpp"

namespace lidvel::velocity {

namespace {

// Two horizontal velocities that no common truth explains (χ²₂ 99.9 %).
bool Disagree(const Vec3& a, const Mat3& ca, const Vec3& b, const Mat3& cb) {
  const Eigen::Vector2d e = (a - b).head<2>();
  const Eigen::Matrix2d S = (ca + cb).topLeftCorner<2, 2>();
  return Mahalanobis2(e, S) > kChi2TwoDof999;
}

}  // namespace

LidarVelocity SecondSightingSearch(const std::vector<Vec3>& P, const std::vector<double>& dt, const LidarVelocityOptions& o,
                                   const LidarVelocity& from_guess, const Vec3& guess, const Eigen::Matrix2d& S) {
  const LidarVelocity searched = EstimateLidarVelocity(P, dt, o, std::nullopt);
  const Eigen::Vector2d e = (searched.v - guess).head<2>();
  if (searched.valid && Mahalanobis2(e, S) <= kChi2TwoDof999) return searched;
  return from_guess;
}

LidarVelocity YoungTrackSearch(const std::vector<Vec3>& P, const std::vector<double>& dt, const LidarVelocityOptions& o,
                               const LidarVelocity& from_guess, const Vec3& guess, const std::optional<Vec3>& centre,
                               double reach_mps, double margin, bool* taken) {
  *taken = false;
  // The crispest velocity on a 2 m/s grid within `reach` of the prediction, on at most
  // kSearchPoints of the returns (every k-th); the estimate started there, as a guess-free one is,
  // only when that start is already crisper than the references.
  constexpr size_t kSearchPoints = 512;
  const size_t every = (P.size() + kSearchPoints - 1) / kSearchPoints;
  std::vector<Vec3> Ps;
  std::vector<double> dts;
  for (size_t i = 0; i < P.size(); i += every) {
    Ps.push_back(P[i]);
    dts.push_back(dt[i]);
  }
  const Vec3 start = SearchCrispestVelocity(Ps, dts, reach_mps, o.search_voxel_m, guess, 1);
  int reference = OccupiedVoxels(P, dt, guess, o.search_voxel_m);
  if (from_guess.valid) reference = std::min(reference, OccupiedVoxels(P, dt, from_guess.v, o.search_voxel_m));
  auto crisper = [&](const Vec3& v, double by) { return OccupiedVoxels(P, dt, v, o.search_voxel_m) < (1 - by) * reference; };
  if (!crisper(start, 0)) return from_guess;   // nothing crisper nearby: no second estimate
  const LidarVelocity searched = EstimateLidarVelocity(P, dt, o, start, centre);
  if (!searched.valid || searched.planes_used == 0) return from_guess;
  // The right basin collapses the returns onto their patches: its best-constrained horizontal
  // direction is better constrained than the wrong basin's.
  auto best_sigma2 = [](const LidarVelocity& l) {
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(l.covariance.topLeftCorner<2, 2>()).eigenvalues()(0);
  };
  if (from_guess.valid && !(best_sigma2(searched) < best_sigma2(from_guess))) return from_guess;
  *taken = crisper(searched.v, margin);
  return *taken ? searched : from_guess;
}

LidarVelocity RecoverySearch(const std::vector<Vec3>& P, const std::vector<double>& dt, const LidarVelocityOptions& o,
                             const LidarVelocity& from_guess, const Vec3& track_v, const Mat3& track_cov, int track_hits,
                             int window, std::optional<SearchMemory>& memory, bool* recovered) {
  *recovered = false;
  const bool doubtful = !from_guess.valid || from_guess.planes_used == 0 ||
                        Disagree(from_guess.v, from_guess.covariance, track_v, track_cov);
  if (!doubtful) return from_guess;
  const LidarVelocity searched = EstimateLidarVelocity(P, dt, o, std::nullopt);
  if (!searched.valid || searched.planes_used == 0) return from_guess;
  const bool confirmed = memory && track_hits - memory->hits <= window &&
                         !Disagree(searched.v, searched.covariance, memory->v, memory->covariance);
  memory = SearchMemory{track_hits, searched.v, searched.covariance};
  *recovered = confirmed;
  return confirmed ? searched : from_guess;
}

}  // namespace lidvel::velocity
