// Whole-body operational-space control with a point contact (Luo et al. 2017, eqs. 1-5, 13; the Python
// specification is core_controller/wbos.py). The stance foot is held still, J_c qddot + Jdot_c qdot = 0:
//
//   Lambda_c = (J_c A^-1 J_c^T)^-1     Jbar_c = A^-1 J_c^T Lambda_c     A^-1 N_c^T = A^-1 - Jbar_c J_c A^-1
//   tau      = (J A^-1 N_c^T S^T)^-1 (u + J (A^-1 N_c^T (b + g) + Jbar_c Jdot_c qdot) - Jdot qdot)
//
// which in single support with the six walking tasks is the general law's square case. Not in the paper,
// the unilateral guard slows the tasks to s u where the normal force would fall below a floor (wbos.py).
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <optional>

namespace wbos {

constexpr int NV = 12;  // floating base (6) + actuated joints
constexpr int NA = 6;   // actuated joints; S selects the last NA velocities
constexpr int NT = 6;   // tasks: z_CoM, torso pitch and roll, swing foot x, y, z

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using VectorNV = Eigen::Matrix<double, NV, 1>;
using MatrixNV = Eigen::Matrix<double, NV, NV>;
using PointJacobian = Eigen::Matrix<double, 3, NV>;
using TaskJacobian = Eigen::Matrix<double, NT, NV>;

struct ContactProjection {
  Eigen::Matrix3d Lambda_c;
  Eigen::Matrix<double, NV, 3> Jbar_c;
  MatrixNV A_inv_NcT;  // A^-1 N_c^T
};

inline ContactProjection project_contact(const MatrixNV& A_inv, const PointJacobian& J_c) {
  ContactProjection c;
  const Eigen::Matrix<double, NV, 3> A_inv_JcT = A_inv * J_c.transpose();
  c.Lambda_c = (J_c * A_inv_JcT).llt().solve(Eigen::Matrix3d::Identity());
  c.Jbar_c = A_inv_JcT * c.Lambda_c;
  c.A_inv_NcT = A_inv - c.Jbar_c * A_inv_JcT.transpose();
  return c;
}

// Actuated torques (Pinocchio's joint order) that make the tasks J accelerate as u.
inline Vector6 wbos_torques(const ContactProjection& c, const VectorNV& nle, const Vector3& dJc_v, const TaskJacobian& J,
                            const Vector6& dJ_v, const Vector6& u) {
  const Vector6 rhs = u + J * (c.A_inv_NcT * nle + c.Jbar_c * dJc_v) - dJ_v;
  const Eigen::Matrix<double, NT, NA> J_A_inv_NcT_St = J * c.A_inv_NcT.rightCols<NA>();
  return J_A_inv_NcT_St.partialPivLu().solve(rhs);
}

// The unilateral guard (wbos.py): the largest s in [0, 1] with f_z(s u) >= min_force, f_z being
// affine in s from f_z_at_rest (u = 0) to f_z (the tasks' u); 0 when none is.
inline double pushing_scale(double f_z, double f_z_at_rest, double min_force) {
  if (f_z >= min_force) return 1.0;
  if (f_z_at_rest <= min_force) return 0.0;
  return (f_z_at_rest - min_force) / (f_z_at_rest - f_z);
}

// Eq. (13): the force of the ground on the stance foot for torques tau,
// f = -Lambda_c (J_c A^-1 (S^T tau - b - g) + Jdot_c qdot).
inline Vector3 contact_force(const ContactProjection& c, const VectorNV& nle, const Vector3& dJc_v, const Vector6& tau) {
  VectorNV generalized = -nle;
  generalized.tail<NA>() += tau;
  return -(c.Jbar_c.transpose() * generalized + c.Lambda_c * dJc_v);
}

// wbos_torques for the tasks at s u, with the unilateral guard's s (1 when off or untouched).
inline Vector6 guarded_torques(const ContactProjection& c, const VectorNV& nle, const Vector3& dJc_v, const TaskJacobian& J,
                               const Vector6& dJ_v, const Vector6& u, std::optional<double> min_force, double& s) {
  s = 1.0;
  const Vector6 tau = wbos_torques(c, nle, dJc_v, J, dJ_v, u);
  if (!min_force) return tau;
  const double f_z = contact_force(c, nle, dJc_v, tau)[2];
  if (f_z >= *min_force) return tau;
  const Vector6 at_rest = wbos_torques(c, nle, dJc_v, J, dJ_v, Vector6::Zero());
  s = pushing_scale(f_z, contact_force(c, nle, dJc_v, at_rest)[2], *min_force);
  return at_rest + s * (tau - at_rest);
}

}  // namespace wbos
