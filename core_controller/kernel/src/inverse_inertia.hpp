// A^-1 of the biped's model, in a translation unit of its own: Pinocchio's library instantiates no
// computeMinverse of a configuration, so this one call is the kernel's longest compile, and apart
// from model.cpp the two build side by side (docs/design.md §1).
#pragma once

#include <Eigen/Core>
#include <pinocchio/multibody/fwd.hpp>

namespace wbos {

// pinocchio::computeMinverse: fills the upper triangle of data.Minv.
void compute_inverse_inertia(const pinocchio::Model& model, pinocchio::Data& data, const Eigen::VectorXd& q);

}  // namespace wbos
