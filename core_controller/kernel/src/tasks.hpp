// The walking tasks [z_CoM, torso pitch (world y), torso roll (world x), swing foot x, y, z]: their
// Jacobian, drift and command u = acc_ref + kp e + kd edot (paper eq. 6). Specification:
// core_controller/tasks.py, stacked as WalkingController.tasks (controller.py) does.
#pragma once

#include <cmath>

#include "gait.hpp"
#include "model.hpp"
#include "params.hpp"

namespace wbos {

struct TaskStack {
  TaskJacobian J;
  Vector6 dJv, u;
};

inline double heading(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

// Torso [pitch, roll] error: the rotation vector of the smallest rotation bringing the torso's up
// axis back to world z (TorsoTiltTask in tasks.py).
inline Eigen::Vector2d tilt_error(const Eigen::Matrix3d& R) {
  const double a = R(0, 2), b = R(1, 2), c = R(2, 2);
  const double s = std::hypot(a, b);
  const double k = s > 1e-12 ? std::atan2(s, c) / s : 1.0;
  return {-a * k, b * k};
}

template <int N>
Eigen::Matrix<double, N, 1> command(const Gains& g, const Eigen::Matrix<double, N, 1>& e, const Eigen::Matrix<double, N, 1>& edot,
                                    const Eigen::Matrix<double, N, 1>& acc_ref = Eigen::Matrix<double, N, 1>::Zero()) {
  return acc_ref + g.kp * e + g.kd * edot;  // acc_ref is the swing's, 0 elsewhere
}

inline TaskStack walking_tasks(const Kinematics& k, int swing, const SwingReference& swing_ref, const ControllerParams& p) {
  TaskStack t;
  t.J.row(0) = k.com.J.row(2);
  t.dJv[0] = k.com.dJv[2];
  t.u[0] = command<1>(p.com_gains, Eigen::Matrix<double, 1, 1>(p.com_height - k.com.pos[2]), Eigen::Matrix<double, 1, 1>(-k.com.vel[2]))[0];
  t.J.row(1) = k.torso_angular.J.row(1);
  t.J.row(2) = k.torso_angular.J.row(0);
  t.dJv.segment<2>(1).setZero();
  t.u.segment<2>(1) = command<2>(p.posture_gains, tilt_error(k.torso_rotation), -Eigen::Vector2d(k.torso_angular.vel[1], k.torso_angular.vel[0]));
  const PointKinematics& foot = k.feet[swing];
  t.J.bottomRows<3>() = foot.J;
  t.dJv.tail<3>() = foot.dJv;
  t.u.tail<3>() = command<3>(p.swing_gains, swing_ref.pos - foot.pos, swing_ref.vel - foot.vel, swing_ref.acc);
  return t;
}

}  // namespace wbos
