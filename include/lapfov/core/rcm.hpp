#pragma once
// Remote-centre-of-motion geometry for a straight (0 degree) scope whose optical axis is the
// shaft axis: the camera z axis passes through the trocar when the RCM constraint holds.
#include <random>
#include <vector>

#include "lapfov/core/se3.hpp"

namespace lapfov::core {

struct RcmState {
  Eigen::Vector2d error_m;  ///< e_r: (x, y) of the trocar point in the cam frame [m]
  double insertion_m = 0;   ///< z of the trocar in the cam frame (negative: trocar behind the lens)
  Mat4 T_base_rcm;          ///< RCM frame: at the axis point nearest the trocar, cam orientation
};

/// RCM state for a camera pose and a trocar point, both in `base`.
inline RcmState rcm_state(const Mat4& T_base_cam, const Vec3& p_base_trocar) noexcept {
  RcmState s;
  const Vec3 p_cam = transform_point(inverse(T_base_cam), p_base_trocar);
  s.error_m = p_cam.head<2>();
  s.insertion_m = p_cam.z();
  s.T_base_rcm = T_base_cam;
  s.T_base_rcm.topRightCorner<3, 1>() = transform_point(T_base_cam, Vec3(0.0, 0.0, p_cam.z()));
  return s;
}

/// Camera pose looking along `view_dir_base` from the point at distance `insertion_m` past the
/// trocar along that direction, camera x axis as close as possible to `x_hint_base`.
inline Mat4 camera_through_trocar(const Vec3& p_base_trocar, const Vec3& view_dir_base,
                                  double insertion_m, const Vec3& x_hint_base) noexcept {
  const Mat3 R = rotation_from_z_and_x_hint(view_dir_base, x_hint_base);
  return make_transform(R, p_base_trocar + insertion_m * R.col(2));
}

/// A smooth random scope path through a trocar: pivoting about it in two angles and moving in and
/// out along the shaft (each coordinate a normalised sum of three sinusoids), sampled every
/// `step_m` of camera-centre travel. This is the RoboDepth collection protocol (SPEC §5): the
/// phantom's sequences are rendered along it and `record_sequence` drives the arm along it.
struct PivotPathOptions {
  int frames = 120;                  ///< poses to emit, the start included
  double step_m = 0.001;             ///< straight-line camera-centre distance between poses [m]
  double pivot_amplitude = 0.05;     ///< largest sideways offset of the view direction (~rad)
  double insertion_amplitude_m = 0;  ///< largest change of the insertion depth [m]
  /// Start exactly at the given camera: each coordinate less its value at the start (the offsets
  /// then reach up to twice the amplitudes). Off: the path's own start, up to one amplitude away
  /// (the phantom's sequences; a robot driven along it would first jump there).
  bool anchored = false;
};

/// Camera poses along such a path about the camera that looks along `view_dir0_base` (a unit
/// vector) from `insertion0_m` past the trocar (its first pose when `anchored`), camera x axis
/// near `x_hint_base` throughout. Draws 27 numbers
/// from `rng` (the path's frequencies, phases and weights).
std::vector<Mat4> pivot_path(const Vec3& p_base_trocar, const Vec3& view_dir0_base,
                             double insertion0_m, const Vec3& x_hint_base,
                             const PivotPathOptions& opt, std::mt19937_64& rng);

}  // namespace lapfov::core
