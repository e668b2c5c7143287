#pragma once
// A small geometric scene shared by the control tests: trocar, scope, camera looking obliquely
// at a floor plane, a static tool tip. Kinematic integration of the servo's flange twist.
#include "lapfov/control/control_period.hpp"
#include "lapfov/control/orientation.hpp"
#include "lapfov/control/servo.hpp"
#include "lapfov/core/rcm.hpp"

namespace lapfov::control::testing {

struct Scene {
  ServoModel model;
  Mat4 T_base_cam0;
  Vec3 p_base_tip;
  ReferencePoints ref;
  Vec3 p_base_plane{0.0, 0.0, 0.0};
  Vec3 n_base_plane{0.0, 0.0, 1.0};
};

inline Scene make_scene(double tip_x = 0.25, double tip_y = -0.18, double tip_depth = 0.13) {
  Scene s;
  s.model.camera = core::PinholeCamera::from_hfov(640, 480, 70.0 * 3.14159265358979 / 180.0);
  s.model.p_base_trocar = Vec3(0.40, 0.0, 0.16);
  s.model.T_ee_cam = core::make_transform(Mat3::Identity(), Vec3(0.0, 0.0, 0.30));
  const double tilt = 25.0 * 3.14159265358979 / 180.0;
  const Vec3 dir(std::sin(tilt), 0.0, -std::cos(tilt));
  s.T_base_cam0 = core::camera_through_trocar(s.model.p_base_trocar, dir, 0.05, Vec3(0, -1, 0));
  s.model.T_base_nls = s.T_base_cam0;
  s.p_base_tip =
      core::transform_point(s.T_base_cam0, Vec3(tip_x * tip_depth, tip_y * tip_depth, tip_depth));
  s.ref = reference_grid(s.p_base_plane, s.n_base_plane, s.T_base_cam0, 5, 0.02);
  return s;
}

/// Ideal measurement of the scene's tip from the flange pose.
inline ServoInput measure(const Scene& s, const Mat4& T_base_ee, double target_depth = 0.10) {
  ServoInput in;
  in.T_base_ee = T_base_ee;
  const Mat4 T_base_cam = T_base_ee * s.model.T_ee_cam;
  const Vec3 p = core::transform_point(core::inverse(T_base_cam), s.p_base_tip);
  in.tip_px = *s.model.camera.project(p);
  in.tip_depth_m = p.z();
  in.target_px = Vec2(s.model.camera.cx, s.model.camera.cy);
  in.target_depth_m = target_depth;
  const AffineFit fit = affine_between_views(T_base_cam, s.model.T_base_nls, s.ref);
  in.A_cam_to_nls = fit.A;
  in.affine_valid = fit.ok;
  return in;
}

/// Exact motion of the flange under a constant twist [v_ee; w] (base) for dt: the spatial twist
/// [v_ee - w x p_ee; w] exponentiated on the left.
inline Mat4 integrate_flange(const Mat4& T_base_ee, const Vec6& twist_base_ee, double dt) {
  Vec6 xi;
  const Vec3 w = twist_base_ee.tail<3>();
  xi.head<3>() = twist_base_ee.head<3>() - w.cross(T_base_ee.topRightCorner<3, 1>());
  xi.tail<3>() = w;
  return core::exp_se3(dt * xi) * T_base_ee;
}

/// One control period's inputs on make_scene(0.3, -0.2, 0.13): the model (7 x 7 reference grid
/// on the floor), the start pose at the UR5's usual start joints, and the ideal measurement.
struct PeriodFixture {
  Scene s = make_scene(0.3, -0.2, 0.13);
  ControlModel model;
  ControlState state;
  TipMeasurement m;
  explicit PeriodFixture(OrientationMode mode = OrientationMode::kMrc, double dt_s = 0.008) {
    s.model.orientation = mode;
    model = ControlModel{s.model, Ur5Model{},
                         reference_grid(Vec3::Zero(), Vec3::UnitZ(), s.T_base_cam0, 7, 0.02)};
    state.T_base_ee = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
    state.q_rad = Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
    state.dt_s = dt_s;
    const ServoInput in = measure(s, state.T_base_ee);
    m.tip_px = in.tip_px;
    m.tip_depth_m = in.tip_depth_m;
    m.target_px = in.target_px;
    m.target_depth_m = in.target_depth_m;
    m.age_s = 0.05;
  }
};

}  // namespace lapfov::control::testing
