#pragma once
// The per-object Kalman filter in the style of AB3DMOT (SPEC §3.6): state
// (x, y, z, θ, l, w, h, s, vx, vy, vz) — box bottom centre, heading, size, detection score,
// velocity — constant velocity over the real dt between measurement times.
#include <Eigen/Core>
#include <optional>

#include "geometry/box.hpp"

namespace lidvel::track {

using State = Eigen::Matrix<double, 11, 1>;
using StateCov = Eigen::Matrix<double, 11, 11>;

struct KalmanOptions {
  double accel_sigma_mps2 = 1.5;        // white acceleration (process noise of the velocity)
  double yaw_rate_sigma_radps = 0.3;    // heading random walk
  double size_sigma_mps = 0.05;         // size random walk (m/√s)
  double box_center_sigma_m = 0.15;     // measurement noise of a detected box centre
  double box_yaw_sigma_deg = 4.0;
  double box_size_sigma_m = 0.10;
  double score_sigma = 0.2;
  double init_velocity_sigma_mps = 10.0; // a new track without a velocity measurement
  double velocity_gate_chi2 = 11.34;    // Huber velocity update beyond this d² (χ²₃ 99 %); 0: plain KF
  // The turning motion model (beyond AB3DMOT): a yaw rate ω beside the state, a random walk fed
  // by the lidar's ω measurements; the prediction follows the arc — the heading turns by ω dt,
  // the velocity rotates with it, the centre moves along the chord — and ω's own uncertainty
  // enters the velocity across its direction once ω has been measured. Off: constant velocity, ω = 0.
  bool turn_model = false;
  double turn_rate_sigma_radps2 = 0.1;  // ω random walk (rad/s per √s) ...
  double init_turn_rate_sigma_radps = 0.2;   // ... never beyond this σ (road users turn at ≲ 0.5 rad/s)
};

struct BoxMeasurement {
  Box3 box;
  double score = 1;
  double center_sigma_m = -1;           // > 0: this detector's own centre noise, else the option
  double center_sigma_along_m = -1;     // > 0: larger noise along the box's length (partial views)
  double refined_sigma_along_m = -1;    // > 0: the centre along the length was refined from the returns (this σ)
  double refined_sigma_across_m = -1;   // > 0: ... across the length
  std::optional<Vec3> velocity;         // world frame
  Mat3 velocity_covariance = Mat3::Identity();
  std::optional<double> yaw_rate;       // rad/s (the lidar's, when it constrains it)
  double yaw_rate_variance = 0;
};

// A measured box centre's horizontal covariance in the box's axes: σ (the measurement's own
// centre σ, else `default_sigma_m`) across, its larger σ along the length when it has one (a box
// fitted to the visible part of an object slides along its length as the view changes); a
// centre refined from the returns along either axis takes that axis's refined σ instead.
Eigen::Matrix2d CenterCovarianceXY(const BoxMeasurement& m, double default_sigma_m);

// The velocity measurement covariance of a Huber update: R_v while the innovation e lies within
// the gate (d² = eᵀ S_v⁻¹ e ≤ gate_chi2, S_v = P_v + R_v), else (d/k) S_v − P_v with k = √gate_chi2,
// so that the innovation covariance grows by d/k and the correction shrinks by k/d.
Mat3 HuberVelocityCovariance(const Vec3& e, const Mat3& P_v, const Mat3& R_v, double gate_chi2);

class KalmanBox {
 public:
  KalmanBox(const BoxMeasurement& m, double t, const KalmanOptions& options);
  void Predict(double t);                        // to absolute time t (dt = t − time())
  void Update(BoxMeasurement m);                 // heading flip corrected against the state
  // A velocity measured only in the plane spanned by B's rows (the camera's tangential plane):
  // z = B v with covariance B C Bᵀ.
  void UpdateVelocityInPlane(const Eigen::Matrix<double, 2, 3>& B, const Vec3& v, const Mat3& covariance);
  double time() const { return t_; }
  const State& x() const { return x_; }
  const StateCov& P() const { return P_; }
  Box3 box() const;
  Vec3 velocity() const { return x_.segment<3>(8); }
  Mat3 velocity_covariance() const { return P_.block<3, 3>(8, 8); }
  // The turn rate (KalmanOptions::turn_model; 0 with variance 0 without it).
  double yaw_rate() const { return omega_; }
  double yaw_rate_variance() const { return omega_var_; }

 private:
  State x_;
  StateCov P_;
  double omega_ = 0, omega_var_ = 0;
  bool omega_measured_ = false;   // until the lidar measures ω the constant-velocity noise covers turns
  double t_;
  KalmanOptions o_;
};

// The filter as it stood before its prediction to now (`before`), updated with a velocity measured
// in the plane of B's rows at its own time t_measurement (the camera's, midway between its images),
// then carried on to t_now: the measurement's age enters through the process noise.
KalmanBox UpdatedInPlaneAt(KalmanBox before, double t_measurement, const Eigen::Matrix<double, 2, 3>& B, const Vec3& v,
                           const Mat3& covariance, double t_now);

}  // namespace lidvel::track
