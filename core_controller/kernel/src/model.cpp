#include "model.hpp"

#include <stdexcept>

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include "inverse_inertia.hpp"

namespace wbos {

namespace pin = pinocchio;

struct BipedModel::Impl {
  pin::Model model;
  pin::Data data;
  std::array<int, NA> q_index{}, v_index{};  // Pinocchio index of each joint, in the backend's order
  std::array<pin::FrameIndex, 2> foot_frame{};
  pin::FrameIndex torso_frame = 0;
  Eigen::VectorXd q, v, zero_v;
  pin::Data::Matrix6x frame_jacobian;
  Kinematics kin;
};

BipedModel::BipedModel(const std::string& urdf, const std::vector<std::string>& actuated_joints,
                       const std::array<std::string, 2>& foot_frames, const std::string& torso_frame)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  pin::urdf::buildModelFromXML(urdf, pin::JointModelFreeFlyer(), m.model);
  if (m.model.nv != NV || static_cast<int>(actuated_joints.size()) != NA)
    throw std::invalid_argument("the compiled kernel is built for a floating base and 6 actuated joints");
  m.data = pin::Data(m.model);
  for (int i = 0; i < NA; ++i) {
    if (!m.model.existJointName(actuated_joints[i])) throw std::invalid_argument("no joint " + actuated_joints[i]);
    const auto& joint = m.model.joints[m.model.getJointId(actuated_joints[i])];
    m.q_index[i] = joint.idx_q();
    m.v_index[i] = joint.idx_v();
  }
  for (int side = 0; side < 2; ++side) m.foot_frame[side] = m.model.getFrameId(foot_frames[side]);
  m.torso_frame = m.model.getFrameId(torso_frame);
  m.q = Eigen::VectorXd::Zero(m.model.nq);
  m.v = m.zero_v = Eigen::VectorXd::Zero(NV);
  m.frame_jacobian = pin::Data::Matrix6x::Zero(6, NV);
  m.kin.torso_angular.pos.setZero();
  m.kin.torso_angular.dJv.setZero();  // d/dt(R) w_body = R [w]x w = 0
}

BipedModel::~BipedModel() = default;
BipedModel::BipedModel(BipedModel&&) noexcept = default;

const Kinematics& BipedModel::kinematics(const double* q, const double* v) {
  Impl& m = *impl_;
  pin::Data& d = m.data;
  Kinematics& k = m.kin;
  for (int i = 0; i < 7; ++i) m.q[i] = q[i];
  for (int i = 0; i < 6; ++i) m.v[i] = v[i];
  for (int i = 0; i < NA; ++i) {
    m.q[m.q_index[i]] = q[7 + i];
    m.v[m.v_index[i]] = v[6 + i];
  }
  // Only what the tick reads, each pass once, which costs less than computeAllTerms as in
  // dynamics.py. A^-1 as there (an LLT of M instead gave torques 2e-9 apart, relative, on a stiff
  // tick); A^-1 and b + g first, as their passes overwrite the kinematics.
  compute_inverse_inertia(m.model, d, m.q);
  d.Minv.triangularView<Eigen::StrictlyLower>() = d.Minv.transpose().triangularView<Eigen::StrictlyLower>();
  k.A_inv = d.Minv;
  pin::nonLinearEffects(m.model, d, m.q, m.v);
  k.nle = d.nle;
  // Placements and velocities, and the classical accelerations at zero joint acceleration: the
  // drift terms Jdot*v.
  pin::forwardKinematics(m.model, d, m.q, m.v, m.zero_v);
  pin::jacobianCenterOfMass(m.model, d, false);  // also fills the joint Jacobians the frames' are read from
  for (int side = 0; side < 2; ++side) {
    m.frame_jacobian.setZero();
    pin::getFrameJacobian(m.model, d, m.foot_frame[side], pin::LOCAL_WORLD_ALIGNED, m.frame_jacobian);  // updates oMf
    k.feet[side].J = m.frame_jacobian.topRows<3>();
  }
  m.frame_jacobian.setZero();
  pin::getFrameJacobian(m.model, d, m.torso_frame, pin::LOCAL_WORLD_ALIGNED, m.frame_jacobian);
  k.torso_angular.J = m.frame_jacobian.bottomRows<3>();
  k.torso_rotation = d.oMf[m.torso_frame].rotation();
  k.torso_position = d.oMf[m.torso_frame].translation();
  pin::centerOfMass(m.model, d, pin::ACCELERATION, false);
  k.com.pos = d.com[0];
  k.com.vel = d.vcom[0];
  k.com.J = d.Jcom;
  k.com.dJv = d.acom[0];
  for (int side = 0; side < 2; ++side) {
    PointKinematics& foot = k.feet[side];
    foot.pos = d.oMf[m.foot_frame[side]].translation();
    foot.vel = foot.J * m.v;
    foot.dJv = pin::getFrameClassicalAcceleration(m.model, d, m.foot_frame[side], pin::LOCAL_WORLD_ALIGNED).linear();
  }
  k.torso_angular.vel = k.torso_angular.J * m.v;
  return k;
}

void BipedModel::torques_to_joint_order(const Vector6& tau_pin, double* tau) const {
  for (int i = 0; i < NA; ++i) tau[i] = tau_pin[impl_->v_index[i] - 6];
}

}  // namespace wbos
