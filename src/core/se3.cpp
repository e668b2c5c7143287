#include "lapfov/core/se3.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/SVD>

namespace lapfov::core {

bool is_rigid(const Mat4& T, double tol, std::string* why) {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!T.allFinite()) return fail("non-finite entries");
  if (std::abs(T(3, 0)) > tol || std::abs(T(3, 1)) > tol || std::abs(T(3, 2)) > tol ||
      std::abs(T(3, 3) - 1.0) > tol)
    return fail("last row is not [0 0 0 1]");
  const Mat3 R = T.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (ortho > tol) {
    std::ostringstream os;
    os << "rotation is not orthonormal (max |R^T R - I| = " << ortho << ")";
    return fail(os.str());
  }
  if (R.determinant() < 0.0) return fail("rotation has det = -1 (a reflection)");
  return true;
}

Mat3 exp_so3(const Vec3& w) noexcept {
  const double theta = w.norm();
  const Mat3 W = skew(w);
  if (theta < 1e-10) return Mat3::Identity() + W + 0.5 * W * W;
  const double a = std::sin(theta) / theta;
  const double b = (1.0 - std::cos(theta)) / (theta * theta);
  return Mat3::Identity() + a * W + b * W * W;
}

Vec3 log_so3(const Mat3& R) noexcept {
  // Eigen's AngleAxis handles the theta ~ pi branch robustly.
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

namespace {
// Left Jacobian of SO(3) and its inverse (Barfoot, "State Estimation for Robotics", 7.1.5).
Mat3 left_jacobian(const Vec3& w) {
  const double theta = w.norm();
  const Mat3 W = skew(w);
  if (theta < 1e-8) return Mat3::Identity() + 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Mat3::Identity() + (1.0 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}
}  // namespace

Mat4 exp_se3(const Vec6& xi) noexcept {
  const Vec3 v = xi.head<3>();
  const Vec3 w = xi.tail<3>();
  return make_transform(exp_so3(w), left_jacobian(w) * v);
}

Vec6 log_se3(const Mat4& T) noexcept {
  const Vec3 w = log_so3(T.topLeftCorner<3, 3>());
  Vec6 xi;
  xi.head<3>() = left_jacobian(w).inverse() * T.topRightCorner<3, 1>();
  xi.tail<3>() = w;
  return xi;
}

Mat4 interpolate(const Mat4& T0, const Mat4& T1, double s) noexcept {
  return T0 * exp_se3(s * log_se3(inverse(T0) * T1));
}

double rotation_angle(const Mat3& R) noexcept {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  return std::acos(c);
}

Mat3 orthonormalize(const Mat3& M) noexcept {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Mat3 rotation_from_z_and_x_hint(const Vec3& z_axis, const Vec3& x_hint) noexcept {
  const Vec3 z = z_axis.normalized();
  Vec3 x = x_hint - x_hint.dot(z) * z;
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  const Vec3 y = z.cross(x);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

}  // namespace lapfov::core
