#include "lapfov/core/linalg.hpp"

#include <cmath>

namespace lapfov::core {

Polar2 polar_decomposition(const Eigen::Matrix2d& A) noexcept {
  // Closed form for 2x2 (no SVD iteration): A = [a b; c d]. The rotation of the polar factor is
  // atan2(c - b, a + d) (Higham, "Functions of Matrices", §8.1 for n = 2) when det A > 0.
  Polar2 out;
  const double a = A(0, 0), b = A(0, 1), c = A(1, 0), d = A(1, 1);
  double phi;
  if (A.determinant() >= 0.0) {
    phi = std::atan2(c - b, a + d);
  } else {
    // Reflection case: A = R(phi) * diag-flip * S'. Use SVD for clarity.
    Eigen::JacobiSVD<Eigen::Matrix2d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix2d U = svd.matrixU();
    U.col(1) *= -1.0;  // moves the sign onto the smallest singular value
    const Eigen::Matrix2d Rm = U * svd.matrixV().transpose();
    phi = std::atan2(Rm(1, 0), Rm(0, 0));
  }
  out.phi = phi;
  out.R << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
  out.S = out.R.transpose() * A;
  out.S = 0.5 * (out.S + out.S.transpose()).eval();
  return out;
}

}  // namespace lapfov::core
