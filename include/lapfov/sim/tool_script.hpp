#pragma once
// Scripted instrument motion (SPEC §9): the one motion script both closed loops use. `servo_sim`
// moves an ideal tip point in a horizontal plane; `deploy`'s phantom moves the rendered
// instrument over the phantom surface. Both take their offsets from tool_script_offset().
//
//   static    the tool does not move
//   relocate  the tool jumps every `relocate_period_s` by `relocate_step_m` times the next entry of
//             a table of five directions, cycling (each scene's table keeps every jump inside its
//             view: the phantom's is the default, servo_sim's oblique scope sets its own)
//   spiral    hold for `spiral_hold_s`, then a spiral whose radius grows linearly to
//             `spiral_radius_m` over `spiral_turns` turns, then hold again to the end
#include <array>
#include <string>

#include <Eigen/Core>

#include "lapfov/core/se3.hpp"

namespace lapfov::sim {

enum class ToolMotion { kStatic, kRelocate, kSpiral };

/// "static" | "relocate" | "spiral"; throws std::invalid_argument naming the choices.
ToolMotion parse_tool_motion(const std::string& s);
const char* to_string(ToolMotion m) noexcept;

struct ToolScriptOptions {
  ToolMotion motion = ToolMotion::kRelocate;
  double duration_s = 24.0;  ///< length of the run (the spiral is timed over it) [s]
  double relocate_period_s = 8.0;
  double relocate_step_m = 0.02;
  /// relocate: the first jump happens at t = 0 (the start view is on target) instead of after
  /// the first period (the start view is already off target).
  bool jump_at_start = false;
  /// The directions of the successive jumps, in units of relocate_step_m (plane x, y).
  std::array<Eigen::Vector2d, 5> relocate_offsets{
      Eigen::Vector2d(0.8, 0.5), Eigen::Vector2d(0.0, -1.0), Eigen::Vector2d(-0.9, 0.3),
      Eigen::Vector2d(-0.3, -0.8), Eigen::Vector2d(0.6, -0.5)};
  double spiral_radius_m = 0.025;
  double spiral_turns = 1.0;
  double spiral_hold_s = 4.0;
  void validate() const;  ///< throws std::invalid_argument naming the first bad field
};

/// Offset of the tool from its start at time t, in the script's plane [m] (x, y).
Eigen::Vector2d tool_script_offset(const ToolScriptOptions& o, double t) noexcept;

/// Index of the relocate jump in force at t (0 before the first jump); 0 for other motions.
int tool_script_segment(const ToolScriptOptions& o, double t) noexcept;

/// Length of one convergence segment [s]: a relocate period, or the whole run.
double tool_script_segment_length_s(const ToolScriptOptions& o) noexcept;

/// The script applied to a point tool in a horizontal plane (servo_sim's ideal tip): it starts
/// on the optical axis of `T_base_view` at `depth_m`, and moves along the view's x axis projected
/// onto the horizontal and its normal. Relocate jumps also alternate the depth (-15 / +12 mm);
/// static holds a fixed point off the image centre and too far, so every error starts non-zero.
struct PlanarToolScript {
  ToolScriptOptions script;
  core::Vec3 p0 = core::Vec3::Zero(), e1 = core::Vec3::UnitX(), e2 = core::Vec3::UnitY();
  PlanarToolScript(const ToolScriptOptions& s, const core::Mat4& T_base_view, double depth_m);
  core::Vec3 at(double t) const noexcept;
};

}  // namespace lapfov::sim
