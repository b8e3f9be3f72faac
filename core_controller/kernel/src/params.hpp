// The controller's parameters, field for field the dataclasses of core_controller (controller.py,
// gait.py, planner.py, fall.py, tasks.py); compiled.py copies them over by name.
#pragma once

#include <array>
#include <cmath>
#include <string>

namespace wbos {

struct Gains {
  double kp = 0.0, kd = 0.0;
};

struct SwingParams {
  double height = 0.0, omega = 0.0, min_swing_time = 0.0, touchdown_depth = 0.0;
  bool velocity_feedforward = false;
  double step_down_speed = 0.0, step_down_after = 0.0, step_delay = 0.0;
  std::string profile = "paper";
  double apex_fraction = 0.0, max_acceleration = 0.0, touchdown_speed = 0.0;
  double nominal_duration() const;
  double smooth_duration() const;
};

struct PlannerParams {
  double step_width = 0.0, max_reach = 0.0, gravity = 0.0, min_vertical_acceleration = 0.0;
  double velocity_gain = 0.0;
  std::array<double, 2> desired_velocity{0.0, 0.0};
  double position_gain = 0.0;
  std::array<double, 2> commanded_velocity{0.0, 0.0};
  std::string reach_origin = "torso";
};

struct WbosParams {
  double min_normal_force = NAN;  // [N] the unilateral guard's floor; NaN (Python's None) is off
};

struct FallCriterion {
  double min_com_height = 0.0, max_tilt = 0.0;
};

struct ControllerParams {
  double com_height = 0.0;
  Gains com_gains, posture_gains, swing_gains;
  SwingParams swing;
  PlannerParams planner;
  FallCriterion fall;
  std::string first_stance = "right";
  WbosParams wbos;
};

}  // namespace wbos
