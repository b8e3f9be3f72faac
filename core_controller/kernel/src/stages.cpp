#include <nanobind/eigen/dense.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "gait.hpp"
#include "model.hpp"
#include "planner.hpp"
#include "tasks.hpp"
#include "wbos.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace wbos {

namespace {

template <class T>
nb::object copy(const T& value) {
  return nb::cast(value, nb::rv_policy::copy);
}

nb::dict point(const PointKinematics& p) {
  nb::dict d;
  d["pos"] = copy(p.pos), d["vel"] = copy(p.vel), d["J"] = copy(p.J), d["dJv"] = copy(p.dJv);
  return d;
}

}  // namespace

void bind_stages(nb::module_& m) {
  nb::class_<BipedModel>(m, "BipedModel")
      .def(nb::init<const std::string&, const std::vector<std::string>&, const std::array<std::string, 2>&, const std::string&>(),
           "urdf"_a, "actuated_joints"_a, "foot_frames"_a, "torso_frame"_a)
      .def(
          "kinematics",
          [](BipedModel& model, State q, State v) {
            require_state(q, v);
            const Kinematics& k = model.kinematics(q.data(), v.data());
            nb::dict d;
            d["A_inv"] = copy(k.A_inv), d["nle"] = copy(k.nle), d["com"] = point(k.com);
            d["torso_rotation"] = copy(k.torso_rotation), d["torso_position"] = copy(k.torso_position);
            d["torso_angular"] = point(k.torso_angular), d["feet"] = nb::make_tuple(point(k.feet[LEFT]), point(k.feet[RIGHT]));
            return d;
          },
          "q"_a, "v"_a, "What a tick reads at the backend state q, v (copies; feet in SIDES order).");

  nb::class_<GaitState>(m, "GaitState")
      .def(nb::init<>())
      .def_rw("stance", &GaitState::stance)
      .def_rw("liftoff_time", &GaitState::liftoff_time)
      .def_rw("liftoff_pos", &GaitState::liftoff_pos)
      .def("start", &GaitState::start, "t"_a, "swing_foot_pos"_a)
      .def(
          "update",
          [](GaitState& gait, double t, bool swing_in_contact, const Vector3& left, const Vector3& right, const SwingParams& p) {
            std::array<PointKinematics, 2> feet;
            feet[LEFT].pos = left, feet[RIGHT].pos = right;
            return gait.update(t, swing_in_contact, feet, p);
          },
          "t"_a, "swing_in_contact"_a, "left"_a, "right"_a, "p"_a, "Switch stance on touchdown of the swing foot; true when it switched.");
  m.def(
      "swing_reference",
      [](double t, const Vector3& liftoff, const Vector2& target_xy, const SwingParams& p) {
        const SwingReference ref = swing_reference(t, liftoff, target_xy, p);
        return std::make_tuple(ref.pos, ref.vel, ref.acc);
      },
      "t"_a, "liftoff"_a, "target_xy"_a, "p"_a, "The swing foot's reference (pos, vel, acc) t seconds after lift-off.");

  nb::class_<StrideVelocity>(m, "StrideVelocity")
      .def(nb::init<>())
      .def("touchdown", &StrideVelocity::touchdown, "t"_a, "com_xy"_a)
      .def_ro("value", &StrideVelocity::value);
  m.def("reach_origin", &reach_origin, "torso_position"_a, "torso_rotation"_a, "side_sign"_a, "hip_width"_a, "p"_a);
  m.def("foot_target", &foot_target, "com_xy"_a, "com_vel_xy"_a, "stride_velocity"_a, "home_xy"_a, "com_z"_a, "com_zdd"_a,
        "side_sign"_a, "heading"_a, "reach_origin"_a, "stance_foot"_a, "p"_a);

  m.def(
      "walking_tasks",
      [](BipedModel& model, State q, State v, int swing, const Vector3& pos, const Vector3& vel, const Vector3& acc,
         const ControllerParams& p) {
        require_state(q, v);
        const TaskStack tasks = walking_tasks(model.kinematics(q.data(), v.data()), swing, SwingReference{pos, vel, acc}, p);
        return std::make_tuple(tasks.J, tasks.dJv, tasks.u);
      },
      "model"_a, "q"_a, "v"_a, "swing"_a, "ref_pos"_a, "ref_vel"_a, "ref_acc"_a, "p"_a,
      "(J, dJv, u) of the six walking tasks at the backend state q, v, the swing foot following the reference.");

  m.def(
      "wbos_torques",
      [](const MatrixNV& A_inv, const VectorNV& nle, const PointJacobian& J_c, const Vector3& dJc_v, const TaskJacobian& J,
         const Vector6& dJ_v, const Vector6& u) { return Vector6(wbos_torques(project_contact(A_inv, J_c), nle, dJc_v, J, dJ_v, u)); },
      "A_inv"_a, "nle"_a, "J_c"_a, "dJc_v"_a, "J"_a, "dJ_v"_a, "u"_a, "Single-support WBOS torques (Pinocchio's joint order).");
  m.def(
      "guarded_torques",
      [](const MatrixNV& A_inv, const VectorNV& nle, const PointJacobian& J_c, const Vector3& dJc_v, const TaskJacobian& J,
         const Vector6& dJ_v, const Vector6& u, std::optional<double> min_force) {
        double s = 1.0;
        const Vector6 tau = guarded_torques(project_contact(A_inv, J_c), nle, dJc_v, J, dJ_v, u, min_force, s);
        return std::make_tuple(tau, s);
      },
      "A_inv"_a, "nle"_a, "J_c"_a, "dJc_v"_a, "J"_a, "dJ_v"_a, "u"_a, "min_force"_a.none(),
      "(tau, s): the WBOS torques with the unilateral guard, the tasks run at s u.");
  m.def(
      "contact_force",
      [](const MatrixNV& A_inv, const VectorNV& nle, const PointJacobian& J_c, const Vector3& dJc_v, const Vector6& tau) {
        return Vector3(contact_force(project_contact(A_inv, J_c), nle, dJc_v, tau));
      },
      "A_inv"_a, "nle"_a, "J_c"_a, "dJc_v"_a, "tau"_a, "Eq. (13): the ground's force on the stance foot.");
}

}  // namespace wbos
