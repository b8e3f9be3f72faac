// The walking controller's tick: state -> tasks and planner -> WBOS torques, as
// core_controller/controller.py (its specification) does it.
#pragma once

#include <array>

#include "gait.hpp"
#include "model.hpp"
#include "params.hpp"
#include "planner.hpp"
#include "tasks.hpp"

namespace wbos {

// One tick's outputs, one flat buffer that Python reads as a NumPy view (layout: compiled.py).
namespace out {
constexpr int TAU = 0, TARGET = 6, SWING_REF = 8, SWING_POS = 11, FOOT_LEFT = 14, FOOT_RIGHT = 17, COM_POS = 20,
              COM_VEL = 23, COM_ACC_CMD = 26, GRF_MODEL = 27, TASK_SCALE = 30, SIZE = 31;
}

struct TickFlags {
  int stance;  // LEFT or RIGHT
  bool switched, fell;
};

// What the tick reads of robot.BipedDescription (compiled.py sets both).
struct RobotGeometry {
  double hip_width = 0.0, max_torque = 0.0;

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = RobotGeometry;
    visit(WBOS_FIELD(hip_width));
    visit(WBOS_FIELD(max_torque));
  }
};

class WalkingController {
 public:
  WalkingController(BipedModel model, const ControllerParams& params, const RobotGeometry& robot);
  // q, v in the backend's conventions (7 + NA, NV values); outputs go to `outputs()`.
  TickFlags step(double t, const double* q, const double* v, bool left_in_contact, bool right_in_contact);
  double* outputs() { return outputs_.data(); }

 private:
  BipedModel model_;
  ControllerParams p_;
  RobotGeometry robot_;
  GaitState gait_;
  StrideVelocity stride_velocity_;
  Vector2 home_xy_ = Vector2::Zero();  // the CoM at the first tick; the home moves at planner.commanded_velocity from start_time_
  double start_time_ = 0.0;
  double com_zdd_ = 0.0;
  bool started_ = false;
  std::array<double, out::SIZE> outputs_{};
};

}  // namespace wbos
