#pragma once
// Small dense linear algebra used by the controller and the MRC: fixed-size, allocation-free.
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace lapfov::core {

/// Damped pseudo-inverse A^+ = A^T (A A^T + lambda^2 I)^-1 for a wide/square A (rows <= cols);
/// lambda = 0 gives the Moore-Penrose inverse of a full-row-rank A. Fixed-size: no heap use.
template <int R, int C>
Eigen::Matrix<double, C, R> damped_pinv_wide(const Eigen::Matrix<double, R, C>& A,
                                             double lambda = 0.0) noexcept {
  static_assert(R <= C, "damped_pinv_wide expects rows <= cols");
  Eigen::Matrix<double, R, R> AAt = A * A.transpose();
  AAt.diagonal().array() += lambda * lambda;
  return A.transpose() * AAt.ldlt().solve(Eigen::Matrix<double, R, R>::Identity());
}

/// Damped pseudo-inverse for a tall/square A (rows >= cols): (A^T A + lambda^2 I)^-1 A^T.
template <int R, int C>
Eigen::Matrix<double, C, R> damped_pinv_tall(const Eigen::Matrix<double, R, C>& A,
                                             double lambda = 0.0) noexcept {
  static_assert(R >= C, "damped_pinv_tall expects rows >= cols");
  Eigen::Matrix<double, C, C> AtA = A.transpose() * A;
  AtA.diagonal().array() += lambda * lambda;
  return AtA.ldlt().solve(A.transpose());
}

/// Moore-Penrose pseudo-inverse of any fixed-size matrix via SVD, singular values below
/// `tol * sigma_max` treated as zero. Robust to rank deficiency.
template <int R, int C>
Eigen::Matrix<double, C, R> pinv_svd(const Eigen::Matrix<double, R, C>& A,
                                     double tol = 1e-10) noexcept {
  Eigen::JacobiSVD<Eigen::Matrix<double, R, C>> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const auto& s = svd.singularValues();
  const double cutoff = tol * (s.size() > 0 ? s(0) : 0.0);
  constexpr int K = (R < C) ? R : C;
  Eigen::Matrix<double, C, R> Sinv = Eigen::Matrix<double, C, R>::Zero();
  for (int i = 0; i < K; ++i)
    if (s(i) > cutoff) Sinv(i, i) = 1.0 / s(i);
  return svd.matrixV() * Sinv * svd.matrixU().transpose();
}

/// Polar decomposition A = R(phi) * S of a 2x2 matrix with S symmetric positive semi-definite,
/// computed as in the paper (A = U D V^T = (U V^T)(V D V^T)). When det A < 0 the orthogonal
/// factor would be a reflection; the flip is moved onto the smallest singular value so R stays a
/// rotation (S then has one negative eigenvalue).
struct Polar2 {
  Eigen::Matrix2d R;  ///< rotation part
  Eigen::Matrix2d S;  ///< symmetric "stretch" part
  double phi = 0.0;   ///< rotation angle of R [rad], in (-pi, pi]
};
Polar2 polar_decomposition(const Eigen::Matrix2d& A) noexcept;

}  // namespace lapfov::core
