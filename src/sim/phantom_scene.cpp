#include "lapfov/sim/phantom_scene.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "lapfov/sim/scenario.hpp"

namespace lapfov::sim {

using core::Mat4;
using core::Vec3;
using core::Vec6;

core::Vec3 tool_reference_point(const ToolState& tool) {
  return tool.tip_base + 0.0035 * tool.axis_base;
}

PhantomScene make_phantom_scene(const PhantomSceneOptions& o, const control::Ur5Model& ur5) {
  const core::PinholeCamera cam = o.camera();
  const double hfov = o.hfov_rad;
  for (int attempt = 0; attempt < 40; ++attempt) {
    std::mt19937_64 rng(o.seed * 7919ull + attempt);
    PhantomScene sc;
    PhantomOptions po;
    po.T_base_phantom = default_T_base_phantom(rng);
    po.texture_px = 1024;
    sc.phantom_seed = rng();
    sc.phantom = make_phantom(po, sc.phantom_seed);
    sc.tool0 = random_tool_on(sc.phantom, rng, 0.015);
    sc.tool_trocar = sc.tool0.tip_base - 0.15 * sc.tool0.axis_base;
    const Vec3 local =
        core::transform_point(core::inverse(sc.phantom.T_base_phantom), sc.tool0.tip_base);
    sc.tip_xy0 = local.head<2>();
    sc.T_base_cam0 = random_view_of(sc.tool0, sc.phantom, o.start_depth_m, o.start_depth_m, hfov,
                                    rng, &sc.scope_trocar);
    const Vec3 p =
        core::transform_point(core::inverse(sc.T_base_cam0), tool_reference_point(sc.tool0));
    const auto px = cam.project(p);
    if (!px || !cam.in_image(*px, 0.2 * cam.height)) continue;
    const Mat4 T_base_ee0 = sc.T_base_cam0 * core::inverse(o.T_ee_cam);
    for (const Vec6& seed :
         {Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0), Vec6(0.0, -1.6, 1.9, -1.9, -1.57, 0.0),
          Vec6(0.5, -1.3, 1.6, -1.9, -1.57, 0.0), Vec6(-0.5, -1.3, 1.6, -1.9, -1.57, 0.0)}) {
      const control::IkResult ik = control::ur5_inverse_numeric(ur5, T_base_ee0, seed, 500);
      if (ik.converged && control::within_position_limits(ur5.limits, ik.q_rad)) {
        sc.q0 = ik.q_rad;
        return sc;
      }
    }
  }
  throw std::runtime_error("no reachable start view of the phantom for seed " +
                           std::to_string(o.seed) + " (try another --seed)");
}

ToolState phantom_tool_at(const PhantomScene& scene, const ToolScriptOptions& script, double t) {
  ToolState tool = scene.tool0;
  const Eigen::Vector2d xy = scene.tip_xy0 + tool_script_offset(script, t);
  Vec3 S, n;
  scene.phantom.surface_at(xy.x(), xy.y(), &S, &n);
  const Vec3 a = (S - scene.tool_trocar).normalized();
  // Jaws pointing into the tissue need room: lift by their projected length (as random_tool_on).
  const double hover = tool.geometry.jaw_length_m * std::max(0.0, -a.dot(n)) + 0.004;
  tool.tip_base = S + hover * n;
  tool.axis_base = (tool.tip_base - scene.tool_trocar).normalized();
  tool.jaw_angle_rad = 0.35 + 0.25 * std::sin(0.7 * t);
  return tool;
}

void move_scene(PhantomScene& sc, const Mat4& T_fix) {
  PhantomOptions po = sc.phantom.options;
  po.T_base_phantom = T_fix * sc.phantom.T_base_phantom;
  sc.phantom = make_phantom(po, sc.phantom_seed);
  sc.tool0.tip_base = core::transform_point(T_fix, sc.tool0.tip_base);
  sc.tool0.axis_base = T_fix.topLeftCorner<3, 3>() * sc.tool0.axis_base;
  sc.tool_trocar = core::transform_point(T_fix, sc.tool_trocar);
  sc.scope_trocar = core::transform_point(T_fix, sc.scope_trocar);
  sc.T_base_cam0 = T_fix * sc.T_base_cam0;
}

}  // namespace lapfov::sim
