#include "controller.hpp"

#include <algorithm>
#include <cmath>

namespace wbos {

namespace {

double side_sign(int side) { return side == LEFT ? 1.0 : -1.0; }

bool has_fallen(const FallCriterion& f, double com_z, const Eigen::Matrix3d& R) {
  const double up = R(2, 2);  // cos(tilt); min/max would turn a NaN into upright
  const double tilt = std::isfinite(up) ? std::acos(std::max(-1.0, std::min(1.0, up))) : INFINITY;
  return !(com_z >= f.min_com_height && tilt <= f.max_tilt);  // NaN counts as a fall
}

void put(double* buffer, int at, const Eigen::Ref<const Eigen::VectorXd>& values) {
  std::copy(values.data(), values.data() + values.size(), buffer + at);
}

}  // namespace

WalkingController::WalkingController(BipedModel model, const ControllerParams& params, const RobotGeometry& robot)
    : model_(std::move(model)), p_(params), robot_(robot) {
  gait_.stance = params.first_stance;
}

TickFlags WalkingController::step(double t, const double* q, const double* v, bool left_in_contact, bool right_in_contact) {
  const Kinematics& k = model_.kinematics(q, v);
  if (!started_) {
    gait_.start(t, k.feet[gait_.swing()].pos);
    home_xy_ = k.com.pos.head<2>();
    start_time_ = t;
    started_ = true;
  }
  const bool in_contact[2] = {left_in_contact, right_in_contact};
  const bool switched = gait_.update(t, in_contact[gait_.swing()], k.feet, p_.swing);
  const int stance = gait_.stance, swing = gait_.swing();
  if (switched) stride_velocity_.touchdown(t, k.com.pos.head<2>());
  const Vector2 home = home_xy_ + (t - start_time_) * Vector2(p_.planner.commanded_velocity[0], p_.planner.commanded_velocity[1]);
  const Vector2 target = foot_target(k.com.pos.head<2>(), k.com.vel.head<2>(), stride_velocity_.value, home, k.com.pos[2], com_zdd_,
                                     side_sign(swing), heading(k.torso_rotation),
                                     reach_origin(k.torso_position, k.torso_rotation, side_sign(swing), robot_.hip_width, p_.planner),
                                     k.feet[stance].pos, p_.planner);
  const SwingReference swing_ref = swing_reference(t - gait_.liftoff_time, gait_.liftoff_pos, target, p_.swing);
  const TaskStack tasks = walking_tasks(k, swing, swing_ref, p_);
  com_zdd_ = tasks.u[0];

  const PointKinematics& stance_foot = k.feet[stance];
  const ContactProjection c = project_contact(k.A_inv, stance_foot.J);
  double scale = 1.0;
  Vector6 tau = guarded_torques(c, k.nle, stance_foot.dJv, tasks.J, tasks.dJv, tasks.u, p_.wbos.min_normal_force, scale);
  for (double& torque : tau) {
    if (!std::isnan(torque)) torque = std::clamp(torque, -robot_.max_torque, robot_.max_torque);  // NaN stays a NaN
  }

  double* o = outputs_.data();
  model_.torques_to_joint_order(tau, o + out::TAU);
  put(o, out::TARGET, target);
  put(o, out::SWING_REF, swing_ref.pos);
  put(o, out::SWING_POS, k.feet[swing].pos);
  put(o, out::FOOT_LEFT, k.feet[LEFT].pos);
  put(o, out::FOOT_RIGHT, k.feet[RIGHT].pos);
  put(o, out::COM_POS, k.com.pos);
  put(o, out::COM_VEL, k.com.vel);
  o[out::COM_ACC_CMD] = com_zdd_;
  put(o, out::GRF_MODEL, contact_force(c, k.nle, stance_foot.dJv, tau));
  o[out::TASK_SCALE] = scale;
  return {stance, switched, has_fallen(p_.fall, k.com.pos[2], k.torso_rotation)};
}

}  // namespace wbos
