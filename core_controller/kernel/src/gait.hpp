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

struct SwingReference {
  Vector3 pos, vel;  // acceleration reference: zero
};

inline SwingReference swing_reference(double t, const Vector3& liftoff, const Eigen::Vector2d& target_xy, const SwingParams& p) {
  const double T = p.nominal_duration();
  const double s = std::min(std::max(t - p.step_delay, 0.0) / T, 1.0);
  const double blend = 0.5 * (1 - std::cos(M_PI * s));
  const double blend_rate = s < 1 ? 0.5 * M_PI / T * std::sin(M_PI * s) : 0.0;
  const double phase = p.omega * std::min(t, 1.5 * T);  // descend until -alpha, then hold
  SwingReference ref;
  ref.pos.head<2>() = liftoff.head<2>() + blend * (target_xy - liftoff.head<2>());
  const double lift = p.height * std::sin(phase);
  const bool clamped = lift < -p.touchdown_depth;
  ref.pos[2] = liftoff[2] + (clamped ? -p.touchdown_depth : lift);
  if (p.step_down_speed != 0.0 && t > p.step_down_after) ref.pos[2] -= p.step_down_speed * (t - p.step_down_after);
  ref.vel.head<2>() = blend_rate * (target_xy - liftoff.head<2>());
  ref.vel[2] = p.velocity_feedforward && t < 1.5 * T && !clamped ? p.height * p.omega * std::cos(phase) : 0.0;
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
