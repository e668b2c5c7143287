#pragma once
// The closed-loop phantom scene of `deploy --source sim` (SPEC §9): a phantom, an instrument that
// enters through its own trocar and follows a ToolScript over the surface, the scope's trocar and
// start view, and a reachable UR5 start configuration.
//
//   const auto scene = lapfov::sim::make_phantom_scene(opts, ur5);
//   const lapfov::sim::ToolState tool = lapfov::sim::phantom_tool_at(scene, script, t);
#include <cstdint>

#include "lapfov/control/ur5.hpp"
#include "lapfov/core/camera.hpp"
#include "lapfov/sim/scene.hpp"
#include "lapfov/sim/tool_script.hpp"

namespace lapfov::sim {

struct PhantomSceneOptions {
  unsigned seed = 3;                             ///< same seed = same scene
  int image_width = 320, image_height = 256;     ///< the scope camera [px]
  double hfov_rad = 1.2217304763960306;          ///< its horizontal field of view (70 deg)
  double start_depth_m = 0.13;                   ///< tip depth of the start view [m]
  core::Mat4 T_ee_cam = core::Mat4::Identity();  ///< hand-eye of the scope
  core::PinholeCamera camera() const {
    return core::PinholeCamera::from_hfov(image_width, image_height, hfov_rad);
  }
};

struct PhantomScene {
  Phantom phantom;
  ToolState tool0;                                    ///< the instrument at t = 0
  core::Vec3 tool_trocar = core::Vec3::Zero();        ///< the instrument's trocar [m]
  core::Vec3 scope_trocar = core::Vec3::Zero();       ///< the scope's trocar (the RCM) [m]
  core::Mat4 T_base_cam0 = core::Mat4::Identity();    ///< start view (the nls reference)
  core::Vec6 q0 = core::Vec6::Zero();                 ///< UR5 joints of the start view [rad]
  Eigen::Vector2d tip_xy0 = Eigen::Vector2d::Zero();  ///< tip start, phantom-local x-y [m]
  std::uint64_t phantom_seed = 0;                     ///< surface seed
  /// The MRC reference plane: the phantom's base plane through the tool tip.
  core::Vec3 plane_point() const { return tool0.tip_base; }
  core::Vec3 plane_normal() const { return phantom.T_base_phantom.block<3, 1>(0, 2); }
};

/// Draws scenes from `seed` until the tip starts inside the image (away from the field stop)
/// and the UR5 reaches the start view; throws std::runtime_error after 40 draws.
PhantomScene make_phantom_scene(const PhantomSceneOptions& o, const control::Ur5Model& ur5);

/// The instrument at time t: its tip hovers over the surface at the script's offset from the
/// start, the shaft pivots about its trocar, the jaws open and close slowly.
ToolState phantom_tool_at(const PhantomScene& scene, const ToolScriptOptions& script, double t);

/// The 3-D point the ground-truth columns track: on the axis 3.5 mm past the jaw pivot, near the
/// centroid of the visible metal, which is what the tip mask's centre of mass measures.
core::Vec3 tool_reference_point(const ToolState& tool);

/// Moves the whole scene rigidly by T_fix (onto a real arm's actual camera pose).
void move_scene(PhantomScene& scene, const core::Mat4& T_fix);

}  // namespace lapfov::sim
