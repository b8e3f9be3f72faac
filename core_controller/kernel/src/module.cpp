// Python bindings (nanobind): the controller tick as one call, the WBOS law for the tests, and frame
// poses at many configurations.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "controller.hpp"
#include "poses.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace wbos;

using State = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Configurations = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

NB_MODULE(wbos_kernel, m) {
  m.doc() = "The wbos-bench walking controller's tick, compiled; core_controller is its specification.";

  nb::class_<Gains>(m, "Gains").def(nb::init<>()).def_rw("kp", &Gains::kp).def_rw("kd", &Gains::kd);
  nb::class_<SwingParams>(m, "SwingParams")
      .def(nb::init<>())
      .def_rw("height", &SwingParams::height)
      .def_rw("omega", &SwingParams::omega)
      .def_rw("min_swing_time", &SwingParams::min_swing_time)
      .def_rw("touchdown_depth", &SwingParams::touchdown_depth)
      .def_rw("velocity_feedforward", &SwingParams::velocity_feedforward)
      .def_rw("step_down_speed", &SwingParams::step_down_speed)
      .def_rw("step_down_after", &SwingParams::step_down_after)
      .def_rw("step_delay", &SwingParams::step_delay)
      .def_rw("profile", &SwingParams::profile)
      .def_rw("apex_fraction", &SwingParams::apex_fraction)
      .def_rw("max_acceleration", &SwingParams::max_acceleration)
      .def_rw("touchdown_speed", &SwingParams::touchdown_speed);
  nb::class_<PlannerParams>(m, "PlannerParams")
      .def(nb::init<>())
      .def_rw("step_width", &PlannerParams::step_width)
      .def_rw("max_reach", &PlannerParams::max_reach)
      .def_rw("gravity", &PlannerParams::gravity)
      .def_rw("min_vertical_acceleration", &PlannerParams::min_vertical_acceleration)
      .def_rw("velocity_gain", &PlannerParams::velocity_gain)
      .def_rw("desired_velocity", &PlannerParams::desired_velocity)
      .def_rw("position_gain", &PlannerParams::position_gain)
      .def_rw("commanded_velocity", &PlannerParams::commanded_velocity)
      .def_rw("reach_origin", &PlannerParams::reach_origin);
  nb::class_<FallCriterion>(m, "FallCriterion")
      .def(nb::init<>())
      .def_rw("min_com_height", &FallCriterion::min_com_height)
      .def_rw("max_tilt", &FallCriterion::max_tilt);
  nb::class_<WbosParams>(m, "WbosParams").def(nb::init<>()).def_rw("min_normal_force", &WbosParams::min_normal_force);
  nb::class_<ControllerParams>(m, "ControllerParams")
      .def(nb::init<>())
      .def_rw("com_height", &ControllerParams::com_height)
      .def_rw("com_gains", &ControllerParams::com_gains)
      .def_rw("posture_gains", &ControllerParams::posture_gains)
      .def_rw("swing_gains", &ControllerParams::swing_gains)
      .def_rw("swing", &ControllerParams::swing)
      .def_rw("planner", &ControllerParams::planner)
      .def_rw("fall", &ControllerParams::fall)
      .def_rw("first_stance", &ControllerParams::first_stance)
      .def_rw("wbos", &ControllerParams::wbos);
  nb::class_<RobotGeometry>(m, "RobotGeometry")
      .def(nb::init<>())
      .def_rw("hip_width", &RobotGeometry::hip_width)
      .def_rw("max_torque", &RobotGeometry::max_torque);

  nb::class_<WalkingController>(m, "WalkingController")
      .def(
          "__init__",
          [](WalkingController* self, const std::string& urdf, const std::vector<std::string>& actuated_joints,
             const std::array<std::string, 2>& foot_frames, const std::string& torso_frame, const ControllerParams& params,
             const RobotGeometry& robot) {
            new (self) WalkingController(BipedModel(urdf, actuated_joints, foot_frames, torso_frame), params, robot);
          },
          "urdf"_a, "actuated_joints"_a, "foot_frames"_a, "torso_frame"_a, "params"_a, "robot"_a)
      .def(
          "step",
          [](WalkingController& c, double t, State q, State v, bool left_in_contact, bool right_in_contact) {
            if (q.shape(0) != 7 + NA || v.shape(0) != NV) throw std::invalid_argument("q must have 13 and v 12 values");
            const TickFlags flags = c.step(t, q.data(), v.data(), left_in_contact, right_in_contact);
            return std::make_tuple(flags.stance, flags.switched, flags.fell);
          },
          "t"_a, "q"_a, "v"_a, "left_in_contact"_a, "right_in_contact"_a,
          "One tick; returns (stance: 0 left, 1 right, switched, fell); the rest is in `outputs`.")
      .def_prop_ro(
          "outputs",
          [](WalkingController& c) { return nb::ndarray<nb::numpy, double, nb::ndim<1>>(c.outputs(), {static_cast<size_t>(out::SIZE)}, nb::handle()); },
          nb::rv_policy::reference_internal, "The last tick's outputs (a view, overwritten by every step).");

  nb::dict layout;
  layout["tau"] = out::TAU, layout["target_xy"] = out::TARGET, layout["swing_ref"] = out::SWING_REF, layout["swing_pos"] = out::SWING_POS;
  layout["foot_left"] = out::FOOT_LEFT, layout["foot_right"] = out::FOOT_RIGHT, layout["com_pos"] = out::COM_POS;
  layout["com_vel"] = out::COM_VEL, layout["com_acc_cmd"] = out::COM_ACC_CMD, layout["grf_model"] = out::GRF_MODEL;
  layout["task_scale"] = out::TASK_SCALE;
  layout["size"] = out::SIZE;
  m.attr("OUTPUT_LAYOUT") = layout;

  m.def(
      "wbos_torques",
      [](const MatrixNV& A_inv, const VectorNV& nle, const PointJacobian& J_c, const Vector3& dJc_v, const TaskJacobian& J,
         const Vector6& dJ_v, const Vector6& u) { return Vector6(wbos_torques(project_contact(A_inv, J_c), nle, dJc_v, J, dJ_v, u)); },
      "A_inv"_a, "nle"_a, "J_c"_a, "dJc_v"_a, "J"_a, "dJ_v"_a, "u"_a, "Single-support WBOS torques (Pinocchio's joint order).");
  m.def(
      "contact_force",
      [](const MatrixNV& A_inv, const VectorNV& nle, const PointJacobian& J_c, const Vector3& dJc_v, const Vector6& tau) {
        return Vector3(contact_force(project_contact(A_inv, J_c), nle, dJc_v, tau));
      },
      "A_inv"_a, "nle"_a, "J_c"_a, "dJc_v"_a, "tau"_a, "Eq. (13): the ground's force on the stance foot.");
  m.def(
      "frame_poses",
      [](const std::string& urdf, const std::vector<std::string>& frames, Configurations q_pin) {
        const size_t n = q_pin.shape(0);
        auto* poses = new std::vector<double>(frame_poses(urdf, frames, q_pin.data(), n, q_pin.shape(1)));
        nb::capsule owner(poses, [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
        return nb::ndarray<nb::numpy, double, nb::ndim<4>>(poses->data(), {frames.size(), n, 4, 4}, owner);
      },
      "urdf"_a, "frames"_a, "q_pin"_a, "World poses (frames x n x 4 x 4) of named frames at n configurations in Pinocchio's order.");
}
