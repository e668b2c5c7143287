#include "lapfov/control/orientation.hpp"

#include <cmath>

#include "lapfov/core/linalg.hpp"

namespace lapfov::control {

using core::Mat3;
using core::Mat4;
using core::Vec3;

ReferencePoints reference_grid(const Vec3& p_base_plane, const Vec3& n_base_plane,
                               const Mat4& T_base_view, int n, double spacing_m) noexcept {
  ReferencePoints ref;
  if (n < 1) return ref;
  if (n * n > ReferencePoints::kCapacity) n = 7;
  const Vec3 nrm = n_base_plane.normalized();
  const Vec3 o = T_base_view.topRightCorner<3, 1>();
  const Vec3 z = T_base_view.block<3, 1>(0, 2);
  const double den = z.dot(nrm);
  // Optical axis meets the plane at o + s z; fall back to the plane point if parallel.
  const Vec3 c =
      std::abs(den) > 1e-9 ? Vec3(o + ((p_base_plane - o).dot(nrm) / den) * z) : p_base_plane;
  Vec3 ex = T_base_view.block<3, 1>(0, 0);
  ex = (ex - ex.dot(nrm) * nrm);
  if (ex.norm() < 1e-9) ex = nrm.unitOrthogonal();
  ex.normalize();
  const Vec3 ey = nrm.cross(ex);
  const double h = 0.5 * (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      ref.p_base[ref.count++] = c + spacing_m * ((i - h) * ex + (j - h) * ey);
  return ref;
}

AffineFit fit_affine(const Eigen::Vector2d* p, const Eigen::Vector2d* q, int count) noexcept {
  AffineFit fit;
  fit.points = count;
  if (count < 3) return fit;
  Eigen::Vector2d mp = Eigen::Vector2d::Zero(), mq = Eigen::Vector2d::Zero();
  for (int i = 0; i < count; ++i) {
    mp += p[i];
    mq += q[i];
  }
  mp /= count;
  mq /= count;
  Eigen::Matrix2d Spp = Eigen::Matrix2d::Zero(), Sqp = Eigen::Matrix2d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d dp = p[i] - mp, dq = q[i] - mq;
    Spp += dp * dp.transpose();
    Sqp += dq * dp.transpose();
  }
  const double det = Spp.determinant();
  if (!(std::abs(det) > 1e-18 * (Spp.squaredNorm() + 1e-300))) return fit;
  fit.A = Sqp * Spp.inverse();
  fit.t = mq - fit.A * mp;
  fit.ok = fit.A.allFinite() && fit.t.allFinite();
  return fit;
}

AffineFit affine_between_views(const Mat4& T_base_cam, const Mat4& T_base_nls,
                               const ReferencePoints& ref) noexcept {
  std::array<Eigen::Vector2d, ReferencePoints::kCapacity> p, q;
  const Mat4 T_cam_base = core::inverse(T_base_cam);
  const Mat4 T_nls_base = core::inverse(T_base_nls);
  int m = 0;
  for (int i = 0; i < ref.count; ++i) {
    const Vec3 a = core::transform_point(T_cam_base, ref.p_base[i]);
    const Vec3 b = core::transform_point(T_nls_base, ref.p_base[i]);
    if (!(a.z() > 1e-6) || !(b.z() > 1e-6)) continue;
    p[m] = a.head<2>() / a.z();
    q[m] = b.head<2>() / b.z();
    ++m;
  }
  return fit_affine(p.data(), q.data(), m);
}

double misorientation_rad(const Eigen::Matrix2d& A_cam_to_nls) noexcept {
  return core::polar_decomposition(A_cam_to_nls).phi;
}

double mrc_theta(const Eigen::Matrix2d& A_cam_to_nls) noexcept {
  return -misorientation_rad(A_cam_to_nls);
}

double ivp_theta(const Mat3& R_base_cam, const Vec3& n_base_horizontal) noexcept {
  const double xn = R_base_cam.col(0).dot(n_base_horizontal);
  const double yn = R_base_cam.col(1).dot(n_base_horizontal);
  if (std::abs(xn) + std::abs(yn) < 1e-12) return 0.0;
  // x(a) = cos a x + sin a y must be normal to n: cos a xn + sin a yn = 0; this branch gives
  // y(a).n = sqrt(xn^2 + yn^2) > 0.
  return std::atan2(-xn, yn);
}

}  // namespace lapfov::control
