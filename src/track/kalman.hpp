#pragma once
// The per-object Kalman filter in the style of AB3DMOT (SPEC §3.6): state
// (x, y, z, θ, l, w, h, s, vx, vy, vz, ω) — box bottom centre, heading, size, detection score,
// velocity, turn rate — constant velocity over the real dt between measurement times (ω ≡ 0); with
// the turn model a constant-turn filter runs beside it and speaks for the track while its turn
// rate is significant.
#include <Eigen/Core>
#include <optional>

#include "geometry/box.hpp"

namespace lidvel::track {

using State = Eigen::Matrix<double, 12, 1>;
using StateCov = Eigen::Matrix<double, 12, 12>;
inline constexpr int kYawRateIndex = 11;   // ω, the turn rate (tracker.kalman.turn_model; else 0 with variance 0),
                                           // right after the velocity (8…10): (v, ω) is one block

struct KalmanOptions {
  double accel_sigma_mps2 = 1.5;        // white acceleration (process noise of the velocity)
  double yaw_rate_sigma_radps = 0.3;    // heading random walk
  double size_sigma_mps = 0.05;         // size random walk (m/√s)
  double box_center_sigma_m = 0.15;     // measurement noise of a detected box centre
  double box_yaw_sigma_deg = 4.0;
  // A box whose heading differs from the track's by more than this (modulo 180°) restarts the
  // track's heading instead of updating it: a fragment's box swaps length and width as its visible
  // face changes, and the turning filter would read the jump as a turn rate. Only where the track's
  // motion does not contradict it: a significantly moving track restarts only to a heading within
  // this of its velocity's direction. ≥ 90: never.
  double box_reorient_deg = 45.0;
  double box_size_sigma_m = 0.10;
  double score_sigma = 0.2;
  double init_velocity_sigma_mps = 10.0; // a new track without a velocity measurement
  double velocity_gate_chi2 = 11.34;    // Huber velocity update beyond this d² (χ²₃ 99 %); 0: plain KF
  bool anchor_grown_boxes = true;       // see BoxMeasurement::kept_face_length
  // The turning motion model (beyond AB3DMOT): a second filter with the turn rate ω in its state
  // (the 12th entry), a random walk; its prediction follows the arc — the heading turns by ω dt,
  // the velocity rotates with it, the centre moves along the chord — linearised about the estimate
  // (an EKF), so the headings and the velocity's turning measure ω beside the lidar's own ω (and
  // the camera's surface velocity through its lever arm). Both filters take every measurement;
  // the track is the turning filter's while its ω is significant (ω²/σ_ω² ≥ turn_significance_chi2),
  // else the constant-velocity one's: a straight object's ω is noise, and its unknown, coupled into
  // the velocity across its direction, would cost the straight objects precision (docs/turning.md).
  // On by default; off: the constant-velocity filter alone, ω = 0 exactly (AB3DMOT).
  bool turn_model = true;
  double turn_rate_sigma_radps2 = 0.1;  // ω random walk (rad/s per √s) ...
  double init_turn_rate_sigma_radps = 0.2;   // ... from this σ, never beyond it (road users turn at ≲ 0.5 rad/s)
  double turn_significance_chi2 = 4.0;
};

struct BoxMeasurement {
  Box3 box;
  double score = 1;
  double center_sigma_m = -1;           // > 0: this detector's own centre noise, else the option
  double center_sigma_along_m = -1;     // > 0: larger noise along the box's length (partial views)
  double refined_sigma_along_m = -1;    // > 0: the centre along the length was refined from the returns (this σ)
  double refined_sigma_across_m = -1;   // > 0: ... across the length
  // A box grown to the track's size from one face per axis (Detection::kept_face_*): that face is
  // what was seen, so the position measured is the face's — the centre plus half the measured
  // extent towards it — against the state's centre plus half the state's extent (with
  // KalmanOptions::anchor_grown_boxes): a box that grows tells its size, not a motion.
  Vec3 kept_face_length = Vec3::Zero();
  Vec3 kept_face_width = Vec3::Zero();
  std::optional<Vec3> velocity;         // world frame
  Mat3 velocity_covariance = Mat3::Identity();
  // The turning filter's measurement (turn_model): (v, ω) together, v of the centre, when the
  // lidar constrains ω; without one it takes `velocity`.
  std::optional<Vec3> turn_velocity;
  Mat3 turn_velocity_covariance = Mat3::Identity();
  std::optional<double> yaw_rate;       // rad/s
  double yaw_rate_variance = 0;
  Vec3 velocity_yaw_covariance = Vec3::Zero();   // Cov(v, ω)
};

// The turning filter's joint measurement as one Gaussian: (v, ω) — `turn_velocity`, `yaw_rate` —
// with their 4×4 covariance (requires both); and the way back into the measurement.
struct JointTurn {
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();   // vx, vy, vz, ω: the state's rows 8…11
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
};
JointTurn JointTurnOf(const BoxMeasurement& m);
void SetJointTurn(BoxMeasurement& m, const JointTurn& j);

// A measured box centre's horizontal covariance in the box's axes: σ (the measurement's own
// centre σ, else `default_sigma_m`) across, its larger σ along the length when it has one (a box
// fitted to the visible part of an object slides along its length as the view changes); a
// centre refined from the returns along either axis takes that axis's refined σ instead.
Eigen::Matrix2d CenterCovarianceXY(const BoxMeasurement& m, double default_sigma_m);

// The velocity measurement covariance of a Huber update: R_v while the innovation e lies within
// the gate (d² = eᵀ S_v⁻¹ e ≤ gate_chi2, S_v = P_v + R_v), else (d/k) S_v − P_v with k = √gate_chi2,
// so that the innovation covariance grows by d/k and the correction shrinks by k/d.
Mat3 HuberVelocityCovariance(const Vec3& e, const Mat3& P_v, const Mat3& R_v, double gate_chi2);

// The velocity of a surface of the object, r (horizontal) from its box centre: v + ω ẑ×r.
struct SurfaceVelocity {
  Vec3 v = Vec3::Zero();
  Vec3 lever = Vec3::Zero();
};

class KalmanBox {
 public:
  KalmanBox(const BoxMeasurement& m, double t, const KalmanOptions& options);
  void Predict(double t);                        // to absolute time t (dt = t − time())
  void Update(BoxMeasurement m);                 // heading flip corrected against the state
  // A velocity measured only in the plane spanned by B's rows (the camera's tangential plane):
  // z = B v with covariance B C Bᵀ for the constant-velocity filter; the turning filter takes the
  // surface's velocity with its lever arm r from the box centre when given, z = B (v + ω ẑ×r),
  // else v as the centre's.
  void UpdateVelocityInPlane(const Eigen::Matrix<double, 2, 3>& B, const Vec3& v, const Mat3& covariance,
                             const std::optional<SurfaceVelocity>& surface = std::nullopt);
  double time() const { return t_; }
  // The track's state: the turning filter's while its ω is significant, else the constant-velocity one's.
  const State& x() const { return Active().x; }
  const StateCov& P() const { return Active().P; }
  Box3 box() const;
  Vec3 velocity() const { return x().segment<3>(8); }
  Mat3 velocity_covariance() const { return P().block<3, 3>(8, 8); }
  // The turn rate (0 with variance 0 while the constant-velocity filter speaks).
  double yaw_rate() const { return x()(kYawRateIndex); }
  double yaw_rate_variance() const { return P()(kYawRateIndex, kYawRateIndex); }
  bool turning() const { return turning_; }
  // The turning filter's own turn rate, significant or not (turn_model; else 0, 0).
  double turn_filter_yaw_rate() const { return ct_ ? ct_->x(kYawRateIndex) : 0.0; }
  double turn_filter_yaw_rate_variance() const { return ct_ ? ct_->P(kYawRateIndex, kYawRateIndex) : 0.0; }

  struct Model {
    State x;
    StateCov P;
    bool turn = false;
  };

 private:
  const Model& Active() const { return turning_ ? *ct_ : cv_; }
  void Select();
  Model cv_;
  std::optional<Model> ct_;
  bool turning_ = false;
  double t_;
  KalmanOptions o_;
};

// The filter as it stood before its prediction to now (`before`), updated with a velocity measured
// in the plane of B's rows at its own time t_measurement (the camera's, midway between its images),
// then carried on to t_now: the measurement's age enters through the process noise.
KalmanBox UpdatedInPlaneAt(KalmanBox before, double t_measurement, const Eigen::Matrix<double, 2, 3>& B, const Vec3& v,
                           const Mat3& covariance, double t_now, const std::optional<SurfaceVelocity>& surface = std::nullopt);

}  // namespace lidvel::track
