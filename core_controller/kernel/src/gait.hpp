// Gait: which foot stands, when stance switches (on the reported touchdown, after a minimum swing
// time), and the swing foot's reference. Specification: core_controller/gait.py.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "model.hpp"
#include "params.hpp"

namespace wbos {

inline double SwingParams::nominal_duration() const { return M_PI / omega; }

inline double SwingParams::smooth_duration() const { return std::sqrt(24.0 * apex_fraction * height / max_acceleration); }

struct SwingReference {
  Vector3 pos, vel, acc;
};

// z, z', z'' of the smooth curve above the lift-off height (gait.py smooth_height).
inline Vector3 smooth_height(double t, const SwingParams& p) {
  const double D = p.smooth_duration(), v = p.touchdown_speed;
  if (t >= D) return {-v * (t - D), -v, 0.0};
  const double apex = p.apex_fraction * p.height, s = t / D, w = s * (1 - s);
  return {apex * 64 * w * w * w + v * D * (s * s * s - s * s * s * s),
          apex * 192 * w * w * (1 - 2 * s) / D + v * (3 * s * s - 4 * s * s * s),
          apex * 384 * w * ((1 - 2 * s) * (1 - 2 * s) - w) / (D * D) + v * (6 * s - 12 * s * s) / D};
}

inline SwingReference swing_reference(double t, const Vector3& liftoff, const Eigen::Vector2d& target_xy, const SwingParams& p) {
  const double T = p.nominal_duration();
  const double s = std::min(std::max(t - p.step_delay, 0.0) / T, 1.0);
  const double blend = 0.5 * (1 - std::cos(M_PI * s));
  const double blend_rate = s < 1 ? 0.5 * M_PI / T * std::sin(M_PI * s) : 0.0;
  SwingReference ref;
  ref.pos.head<2>() = liftoff.head<2>() + blend * (target_xy - liftoff.head<2>());
  ref.vel.head<2>() = blend_rate * (target_xy - liftoff.head<2>());
  ref.acc.setZero();
  Vector3 z = Vector3::Zero();  // height above lift-off, its rate and acceleration
  if (p.profile == SwingProfile::smooth) {
    z = smooth_height(t, p);
  } else {
    const double phase = p.omega * std::min(t, 1.5 * T);  // descend until -alpha, then hold
    z[0] = p.height * std::sin(phase);
    if (p.velocity_feedforward && t < 1.5 * T) z[1] = p.height * p.omega * std::cos(phase);
  }
  if (z[0] < -p.touchdown_depth) z = Vector3(-p.touchdown_depth, 0.0, 0.0);
  ref.pos[2] = liftoff[2] + z[0];
  if (p.step_down_speed != 0.0 && t > p.step_down_after) ref.pos[2] -= p.step_down_speed * (t - p.step_down_after);
  ref.vel[2] = z[1];
  ref.acc[2] = z[2];
  return ref;
}

struct GaitState {
  int stance = RIGHT;
  double liftoff_time = 0.0;
  Vector3 liftoff_pos = Vector3::Zero();

  int swing() const { return 1 - stance; }

  void start(double t, const Vector3& swing_foot_pos) {
    liftoff_time = t;
    liftoff_pos = swing_foot_pos;
  }

  // Switch stance on touchdown of the swing foot; true when it switched.
  bool update(double t, bool swing_in_contact, const std::array<PointKinematics, 2>& feet, const SwingParams& p) {
    if (!swing_in_contact || t - liftoff_time < p.min_swing_time) return false;
    stance = swing();
    start(t, feet[swing()].pos);
    return true;
  }
};

}  // namespace wbos
