// Foot placement (paper eqs. 11-12), re-evaluated every tick of the swing:
//   rho = xi + xidot / omega + w_side,   omega = sqrt((g + zddot) / z),
// clamped to the reachable disc. Specification: core_controller/planner.py.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>

#include "params.hpp"

namespace wbos {

using Vector2 = Eigen::Vector2d;

inline Vector2 capture_point(const Vector2& com_xy, const Vector2& com_vel_xy, double com_z, double com_zdd, const PlannerParams& p) {
  const double omega = std::sqrt(std::max(p.gravity + com_zdd, (1 + p.min_vertical_acceleration) * p.gravity) / com_z);
  return com_xy + com_vel_xy / omega;
}

// The point of the disc {|r - origin| <= reach, r on the ground plane} nearest the target.
inline Vector2 clamp_to_reach(const Vector2& target_xy, const Eigen::Vector3d& origin, double ground_z, double reach) {
  const double height = origin[2] - ground_z;
  const double radius = std::sqrt(std::max(reach * reach - height * height, 0.0));
  const Vector2 offset = target_xy - origin.head<2>();
  const double distance = std::hypot(offset[0], offset[1]);
  if (distance <= radius) return target_xy;
  return origin.head<2>() + offset * (radius / distance);
}

// The centre of the reachable disc: the torso's origin (the paper's) or the swing leg's hip.
inline Eigen::Vector3d reach_origin(const Eigen::Vector3d& torso_position, const Eigen::Matrix3d& torso_rotation, double side_sign,
                                    double hip_width, const PlannerParams& p) {
  if (p.reach_origin == ReachOrigin::torso) return torso_position;
  return torso_position + torso_rotation * Eigen::Vector3d(0.0, side_sign * hip_width / 2, 0.0);
}

// Target (x, y) of the swing foot; side_sign is +1 for the left foot, -1 for the right.
inline Vector2 foot_target(const Vector2& com_xy, const Vector2& com_vel_xy, const Vector2& stride_velocity, const Vector2& home_xy,
                           double com_z, double com_zdd, double side_sign, double heading, const Eigen::Vector3d& reach_origin,
                           const Eigen::Vector3d& stance_foot, const PlannerParams& p) {
  const double c = std::cos(heading), s = std::sin(heading);
  const Vector2 forward(c, s), lateral(-s, c);
  Vector2 rho = capture_point(com_xy, com_vel_xy, com_z, com_zdd, p) + side_sign * p.step_width * lateral;
  if (p.velocity_gain != 0.0) {
    const Vector2 desired = p.desired_velocity[0] * forward + p.desired_velocity[1] * lateral;
    rho = rho + p.velocity_gain * (stride_velocity - desired);
  }
  if (p.position_gain != 0.0) rho = rho + p.position_gain * (com_xy - home_xy);
  return clamp_to_reach(rho, reach_origin, stance_foot[2], p.max_reach);
}

// CoM velocity averaged over the last complete stride (three touchdowns), updated at each touchdown.
class StrideVelocity {
 public:
  void touchdown(double t, const Vector2& com_xy) {
    if (count_ == 3) {
      times_[0] = times_[1], times_[1] = times_[2];
      points_[0] = points_[1], points_[1] = points_[2];
    } else {
      ++count_;
    }
    times_[count_ - 1] = t;
    points_[count_ - 1] = com_xy;
    if (count_ == 3) value = (points_[2] - points_[0]) / (times_[2] - times_[0]);
  }
  Vector2 value = Vector2::Zero();

 private:
  int count_ = 0;
  std::array<double, 3> times_{};
  std::array<Vector2, 3> points_;
};

}  // namespace wbos
