// Frame poses of the biped at many configurations at once: the compiled twin of
// BipedModel.frame_poses (core_controller/dynamics.py), which recordings and the slip figure call on
// every recorded or held tick of a run.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace wbos {

// World poses (frames x n x 4 x 4, row-major homogeneous) of the frames named, at the n configurations
// q_pin (n x nq, row-major, Pinocchio's order).
std::vector<double> frame_poses(const std::string& urdf, const std::vector<std::string>& frames, const double* q_pin, std::size_t n,
                                std::size_t nq);

}  // namespace wbos
