#pragma once
// The fixed-size types of the control layer (Eigen only, SPEC §2).
#include <Eigen/Core>

#include "lapfov/core/se3.hpp"

namespace lapfov::control {

using core::Mat3;
using core::Mat4;
using core::Vec3;
using core::Vec6;
using Vec2 = Eigen::Vector2d;
using Vec4 = Eigen::Vector4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

}  // namespace lapfov::control
