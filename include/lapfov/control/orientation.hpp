#pragma once
// View orientation: the affine map from the current view to the natural-line-of-sight (`nls`)
// view of a scene plane, its polar decomposition (paper §II-C.1, Eq. 3-4), the MRC roll
// theta* = argmin |phi|, the IVP-style horizon roll (baseline), and the misorientation metric.
//
// All image coordinates here are *normalised* (x = X/Z, y = Y/Z in the OpenCV optical frame), so
// the map does not depend on the intrinsics and a roll about the optical axis is an exact 2-D
// rotation about the origin.
//
// Usage:
// \code
//   ReferencePoints ref = reference_grid(p_base_plane, n_base_plane, T_base_nls, 5, 0.02);
//   AffineFit fit = affine_between_views(T_base_cam, T_base_nls, ref);  // cam -> nls
//   double theta = mrc_theta(fit.A);                // roll to apply about +z_cam [rad]
//   double phi_deg = misorientation_rad(fit.A) * 180 / pi;
// \endcode
#include <array>

#include <Eigen/Core>

#include "lapfov/core/se3.hpp"

namespace lapfov::control {

/// Fixed-capacity set of reference points on the scene plane, in base (no heap in the loop).
struct ReferencePoints {
  static constexpr int kCapacity = 49;
  std::array<core::Vec3, kCapacity> p_base{};
  int count = 0;
};

/// An n x n grid (n <= 7) with `spacing_m` between points, on the plane through `p_base_plane`
/// with normal `n_base_plane`, centred where the optical axis of `T_base_view` meets the plane and
/// aligned with that view's x axis (the calibration boards of the paper's Fig. 6).
ReferencePoints reference_grid(const core::Vec3& p_base_plane, const core::Vec3& n_base_plane,
                               const core::Mat4& T_base_view, int n, double spacing_m) noexcept;

/// Affine map q = A p + t between two sets of normalised image points.
struct AffineFit {
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  int points = 0;
  bool ok = false;  ///< false: fewer than 3 usable points or degenerate geometry
};

/// Least-squares affine map taking the normalised coordinates of the reference points in the
/// camera `T_base_cam` to those in the camera `T_base_nls` (paper Eq. 3: p_0 = A p_theta + t).
/// Points behind either camera are skipped.
AffineFit affine_between_views(const core::Mat4& T_base_cam, const core::Mat4& T_base_nls,
                               const ReferencePoints& ref) noexcept;

/// Least squares from point pairs (p_i -> q_i), first `count` entries.
AffineFit fit_affine(const Eigen::Vector2d* p, const Eigen::Vector2d* q, int count) noexcept;

/// Misorientation phi [rad] in (-pi, pi]: the rotation angle of the polar decomposition
/// A = R(phi) S (paper Eq. 4, via lapfov::core::polar_decomposition).
double misorientation_rad(const Eigen::Matrix2d& A_cam_to_nls) noexcept;

/// MRC (paper §II-C.1): the roll theta* about +z of the current camera that minimises |phi|.
/// Rolling the camera by theta maps A to A R(theta), whose polar rotation is R(phi) R(theta)
/// (the polar factor of A Q is U Q for any rotation Q), so phi(theta) = phi + theta and the
/// minimiser is closed-form: theta* = -phi. No 1-D search is needed.
double mrc_theta(const Eigen::Matrix2d& A_cam_to_nls) noexcept;

/// IVP-style baseline (our reading of Yang et al. 2019, SPEC §9): the roll about +z_cam that puts
/// the camera x axis into the virtual horizontal plane fixed at start-up, i.e. the plane whose
/// normal is the y axis of the `nls` camera; of the two solutions the one keeping y_cam on the
/// same side (image not upside down). Returns 0 when the optical axis is along the normal.
double ivp_theta(const core::Mat3& R_base_cam, const core::Vec3& n_base_horizontal) noexcept;

}  // namespace lapfov::control
