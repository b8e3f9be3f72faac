#include "inverse_inertia.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

namespace wbos {

void compute_inverse_inertia(const pinocchio::Model& model, pinocchio::Data& data, const Eigen::VectorXd& q) {
  pinocchio::computeMinverse(model, data, q);
}

}  // namespace wbos
