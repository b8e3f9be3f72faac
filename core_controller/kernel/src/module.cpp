// Python bindings (nanobind): the parameters, the controller tick as one call, its stages for the
// tests (stages.cpp), and frame poses at many configurations.
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <optional>
#include <string>
#include <type_traits>

#include "bindings.hpp"
#include "controller.hpp"
#include "poses.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using namespace wbos;

using Configurations = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

namespace {

template <class Member>
struct MemberType;
template <class Struct, class T>
struct MemberType<T Struct::*> {
  using type = T;
};

template <class T>
struct IsArray : std::false_type {};
template <class T, size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};

template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};

// A field's type as the Python dataclasses annotate it (compiled.py compares the two): float,
// bool, float | None, tuple[float, float], Literal['a', 'b'] for an enum, or a nested struct's name.
template <class T>
std::string annotation() {
  if constexpr (std::is_same_v<T, double>) {
    return "float";
  } else if constexpr (std::is_same_v<T, bool>) {
    return "bool";
  } else if constexpr (IsOptional<T>::value) {
    return annotation<typename T::value_type>() + " | None";
  } else if constexpr (IsArray<T>::value) {
    std::string items;
    for (size_t i = 0; i < std::tuple_size_v<T>; ++i) items += (i ? ", " : "") + annotation<typename T::value_type>();
    return "tuple[" + items + "]";
  } else if constexpr (std::is_enum_v<T>) {
    std::string items;
    for (const auto& [name, value] : choices(T{})) items += (items.empty() ? "'" : ", '") + std::string(name) + "'";
    return "Literal[" + items + "]";
  } else {
    return nb::cast<std::string>(nb::type<T>().attr("__name__"));  // bound before (NB_MODULE's order)
  }
}

template <class E>
void bind_choices(nb::module_& m, const char* name) {
  nb::enum_<E> choice(m, name);
  for (const auto& [text, value] : choices(E{})) choice.value(text, value);
}

// A parameter struct's class, generated from its visit_fields: an attribute per field, and FIELDS
// (name -> annotation, in declaration order) for compiled.py's copy and the tests.
template <class T>
void bind_params(nb::module_& m, const char* name) {
  nb::class_<T> cls(m, name);
  cls.def(nb::init<>());
  nb::dict fields;
  T::visit_fields([&](const char* field, auto member) {
    cls.def_rw(field, member);
    fields[field] = annotation<typename MemberType<decltype(member)>::type>();
  });
  cls.attr("FIELDS") = fields;
}

}  // namespace

NB_MODULE(wbos_kernel, m) {
  m.doc() = "The wbos-bench walking controller's tick, compiled; core_controller is its specification.";

  bind_choices<Side>(m, "Side");
  bind_choices<SwingProfile>(m, "SwingProfile");
  bind_choices<ReachOrigin>(m, "ReachOrigin");
  bind_params<Gains>(m, "Gains");  // nested structs before the structs that hold them
  bind_params<SwingParams>(m, "SwingParams");
  bind_params<PlannerParams>(m, "PlannerParams");
  bind_params<FallCriterion>(m, "FallCriterion");
  bind_params<WbosParams>(m, "WbosParams");
  bind_params<ControllerParams>(m, "ControllerParams");
  bind_params<RobotGeometry>(m, "RobotGeometry");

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
            require_state(q, v);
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

  bind_stages(m);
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
