// What module.cpp and stages.cpp share: the state arrays Python passes, and the stages' bindings.
#pragma once

#include <stdexcept>

#include <nanobind/ndarray.h>

#include "wbos.hpp"

namespace wbos {

using State = nanobind::ndarray<const double, nanobind::ndim<1>, nanobind::c_contig, nanobind::device::cpu>;

// q, v in the backend's conventions (model.hpp).
inline void require_state(const State& q, const State& v) {
  if (q.shape(0) != 7 + NA || v.shape(0) != NV) throw std::invalid_argument("q must have 13 and v 12 values");
}

// The tick's stages one by one (gait, planner, tasks, WBOS, and the model they read), each against
// its Python specification in tests/test_kernel_stages.py; the tick itself stays one call.
void bind_stages(nanobind::module_& m);

}  // namespace wbos
