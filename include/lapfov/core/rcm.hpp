#pragma once
// Remote-centre-of-motion geometry for a straight (0 degree) scope whose optical axis is the
// shaft axis: the camera z axis passes through the trocar when the RCM constraint holds.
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

}  // namespace lapfov::core
