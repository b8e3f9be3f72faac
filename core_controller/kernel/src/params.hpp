// The controller's parameters. Their specification, with units and meanings, is the dataclasses of
// core_controller (controller.py, tasks.py, gait.py, planner.py, fall.py, wbos.py), whose defaults
// these are. Each struct lists its fields once, in `visit_fields`: module.cpp generates the bindings
// from it and compiled.py copies the Python values over by it. Python's string choices are enums
// here, converted once by that copy, so that the tick compares no string (docs/design.md §1).
#pragma once

#include <array>
#include <optional>
#include <utility>

namespace wbos {

// A field's name and member pointer, for a visitor: visit(WBOS_FIELD(height)) in the struct `Self`.
#define WBOS_FIELD(field) #field, &Self::field

// Index of a side, in robot.SIDES order.
enum Side : int { LEFT = 0, RIGHT = 1 };
enum class SwingProfile { paper, smooth };
enum class ReachOrigin { torso, hip };

// Each choice's Python string, in the order of the Python Literal.
constexpr std::array<std::pair<const char*, Side>, 2> choices(Side) { return {{{"left", LEFT}, {"right", RIGHT}}}; }
constexpr std::array<std::pair<const char*, SwingProfile>, 2> choices(SwingProfile) {
  return {{{"paper", SwingProfile::paper}, {"smooth", SwingProfile::smooth}}};
}
constexpr std::array<std::pair<const char*, ReachOrigin>, 2> choices(ReachOrigin) {
  return {{{"torso", ReachOrigin::torso}, {"hip", ReachOrigin::hip}}};
}

struct Gains {
  double kp = 0.0, kd = 0.0;  // tasks.Gains has no defaults: each of ControllerParams' gains names its own

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = Gains;
    visit(WBOS_FIELD(kp));
    visit(WBOS_FIELD(kd));
  }
};

struct SwingParams {
  double height = 0.2;
  double omega = 30.0;
  double min_swing_time = 0.05;
  double touchdown_depth = 0.05;
  bool velocity_feedforward = false;
  double step_down_speed = 0.0;
  double step_down_after = 0.25;
  double step_delay = 0.03;
  SwingProfile profile = SwingProfile::smooth;
  double apex_fraction = 0.25;
  double max_acceleration = 50.0;
  double touchdown_speed = 0.3;

  double nominal_duration() const;
  double smooth_duration() const;

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = SwingParams;
    visit(WBOS_FIELD(height));
    visit(WBOS_FIELD(omega));
    visit(WBOS_FIELD(min_swing_time));
    visit(WBOS_FIELD(touchdown_depth));
    visit(WBOS_FIELD(velocity_feedforward));
    visit(WBOS_FIELD(step_down_speed));
    visit(WBOS_FIELD(step_down_after));
    visit(WBOS_FIELD(step_delay));
    visit(WBOS_FIELD(profile));
    visit(WBOS_FIELD(apex_fraction));
    visit(WBOS_FIELD(max_acceleration));
    visit(WBOS_FIELD(touchdown_speed));
  }
};

struct PlannerParams {
  double step_width = 0.08;
  double max_reach = 0.88;
  double gravity = 9.81;  // robot.STANDARD_GRAVITY
  double min_vertical_acceleration = -0.8;
  double velocity_gain = 0.0;
  std::array<double, 2> desired_velocity{0.0, 0.0};
  double position_gain = 0.1;
  std::array<double, 2> commanded_velocity{0.0, 0.0};
  ReachOrigin reach_origin = ReachOrigin::torso;

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = PlannerParams;
    visit(WBOS_FIELD(step_width));
    visit(WBOS_FIELD(max_reach));
    visit(WBOS_FIELD(gravity));
    visit(WBOS_FIELD(min_vertical_acceleration));
    visit(WBOS_FIELD(velocity_gain));
    visit(WBOS_FIELD(desired_velocity));
    visit(WBOS_FIELD(position_gain));
    visit(WBOS_FIELD(commanded_velocity));
    visit(WBOS_FIELD(reach_origin));
  }
};

struct FallCriterion {
  double min_com_height = 0.6;
  double max_tilt = 0.8;

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = FallCriterion;
    visit(WBOS_FIELD(min_com_height));
    visit(WBOS_FIELD(max_tilt));
  }
};

struct WbosParams {
  std::optional<double> min_normal_force = 50.0;  // the unilateral guard's floor; none is the paper's law

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = WbosParams;
    visit(WBOS_FIELD(min_normal_force));
  }
};

struct ControllerParams {
  double com_height = 0.9;
  Gains com_gains{1600.0, 80.0};
  Gains posture_gains{400.0, 40.0};
  Gains swing_gains{400.0, 40.0};
  SwingParams swing;
  PlannerParams planner;
  FallCriterion fall;
  Side first_stance = RIGHT;
  WbosParams wbos;

  template <class Visitor>
  static void visit_fields(Visitor&& visit) {
    using Self = ControllerParams;
    visit(WBOS_FIELD(com_height));
    visit(WBOS_FIELD(com_gains));
    visit(WBOS_FIELD(posture_gains));
    visit(WBOS_FIELD(swing_gains));
    visit(WBOS_FIELD(swing));
    visit(WBOS_FIELD(planner));
    visit(WBOS_FIELD(fall));
    visit(WBOS_FIELD(first_stance));
    visit(WBOS_FIELD(wbos));
  }
};

}  // namespace wbos
