// The biped's Pinocchio model and what one control tick reads from it (core_controller/dynamics.py).
// Conventions as there: backend state in, q = [base xyz, quat xyzw, joints], v = [base twist in the
// LOCAL frame, joint rates], joints in the backend's (ACTUATED_JOINTS) order, mapped by name.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "params.hpp"
#include "wbos.hpp"

namespace wbos {

struct PointKinematics {
  Vector3 pos, vel, dJv;
  PointJacobian J;
};

struct Kinematics {
  MatrixNV A_inv;
  VectorNV nle;  // b + g
  PointKinematics com;
  Eigen::Matrix3d torso_rotation;
  Vector3 torso_position;
  PointKinematics torso_angular;  // world angular velocity: J, vel; its drift is zero, pos unused
  std::array<PointKinematics, 2> feet;
};

class BipedModel {
 public:
  BipedModel(const std::string& urdf, const std::vector<std::string>& actuated_joints,
             const std::array<std::string, 2>& foot_frames, const std::string& torso_frame);
  ~BipedModel();
  BipedModel(BipedModel&&) noexcept;

  // The arrays are the backend's: 7 + NA positions, NV velocities.
  const Kinematics& kinematics(const double* q, const double* v);
  // Actuated torques in Pinocchio's joint order -> the backend's order.
  void torques_to_joint_order(const Vector6& tau_pin, double* tau) const;

 private:
  struct Impl;  // keeps Pinocchio's headers out of the other translation units
  std::unique_ptr<Impl> impl_;
};

}  // namespace wbos
