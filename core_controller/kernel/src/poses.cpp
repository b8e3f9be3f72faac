#include "poses.hpp"

#include <stdexcept>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

namespace wbos {

namespace pin = pinocchio;

std::vector<double> frame_poses(const std::string& urdf, const std::vector<std::string>& frames, const double* q_pin, std::size_t n,
                                std::size_t nq) {
  pin::Model model;
  pin::urdf::buildModelFromXML(urdf, pin::JointModelFreeFlyer(), model);
  if (nq != static_cast<std::size_t>(model.nq)) throw std::invalid_argument("each configuration must have " + std::to_string(model.nq) + " values");
  pin::Data data(model);
  std::vector<pin::FrameIndex> ids;
  for (const std::string& name : frames) {
    if (!model.existFrame(name)) throw std::invalid_argument("no frame " + name);
    ids.push_back(model.getFrameId(name));
  }
  std::vector<double> poses(frames.size() * n * 16);
  for (std::size_t k = 0; k < n; ++k) {
    pin::forwardKinematics(model, data, Eigen::Map<const Eigen::VectorXd>(q_pin + k * model.nq, model.nq));
    for (std::size_t j = 0; j < ids.size(); ++j) {
      const Eigen::Matrix4d pose = pin::updateFramePlacement(model, data, ids[j]).toHomogeneousMatrix();
      Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(poses.data() + (j * n + k) * 16) = pose;
    }
  }
  return poses;
}

}  // namespace wbos
