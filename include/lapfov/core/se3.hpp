#pragma once
// SE(3) helpers on plain 4x4 homogeneous matrices.
//
// Naming: T_a_b is the pose of frame b expressed in frame a, so that
// p_a = T_a_b * p_b and T_a_c = T_a_b * T_b_c (SPEC §1).
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lapfov::core {

using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Skew-symmetric matrix with skew(a) * b == a.cross(b).
inline Mat3 skew(const Vec3& a) noexcept {
  Mat3 S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

/// Homogeneous transform from a rotation and a translation.
inline Mat4 make_transform(const Mat3& R, const Vec3& t) noexcept {
  Mat4 T = Mat4::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

/// Inverse of a rigid transform: [R^T, -R^T t].
inline Mat4 inverse(const Mat4& T) noexcept {
  const Mat3 Rt = T.topLeftCorner<3, 3>().transpose();
  return make_transform(Rt, -Rt * T.topRightCorner<3, 1>());
}

/// T_a_c from T_a_b and T_b_c.
inline Mat4 compose(const Mat4& T_a_b, const Mat4& T_b_c) noexcept {
  return T_a_b * T_b_c;
}

/// Applies T to a point.
inline Vec3 transform_point(const Mat4& T, const Vec3& p) noexcept {
  return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}

/// True when T is a finite rigid transform: R^T R = I, det R = +1, last row [0 0 0 1].
/// On failure, *why (if given) says which check failed.
bool is_rigid(const Mat4& T, double tol = 1e-6, std::string* why = nullptr);

/// so(3) exponential (Rodrigues): rotation of |w| rad about w/|w|.
Mat3 exp_so3(const Vec3& w) noexcept;
/// so(3) logarithm, the inverse of exp_so3 for angles in [0, pi].
Vec3 log_so3(const Mat3& R) noexcept;

/// SE(3) exponential of the twist xi = [v; w] (translation first).
Mat4 exp_se3(const Vec6& xi) noexcept;
/// SE(3) logarithm, [v; w].
Vec6 log_se3(const Mat4& T) noexcept;

/// Geodesic interpolation T0 -> T1, s in [0, 1]: T0 * exp(s * log(T0^-1 T1)).
Mat4 interpolate(const Mat4& T0, const Mat4& T1, double s) noexcept;

/// Rotation angle of R in radians, in [0, pi].
double rotation_angle(const Mat3& R) noexcept;

/// Nearest rotation to M in the Frobenius sense (SVD), with det = +1.
Mat3 orthonormalize(const Mat3& M) noexcept;

/// Rotation whose z axis is `z_axis` (normalised) and whose x axis is as close as possible to
/// `x_hint` (projected onto the plane normal to z). Used to build look-at camera/RCM frames.
Mat3 rotation_from_z_and_x_hint(const Vec3& z_axis, const Vec3& x_hint) noexcept;

}  // namespace lapfov::core
