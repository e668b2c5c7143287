#include "lapfov/sim/tool_script.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "lapfov/core/enum_names.hpp"

namespace lapfov::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

constexpr const char* kMotionNames[] = {"static", "relocate", "spiral"};

ToolMotion parse_tool_motion(const std::string& s) {
  return core::enum_parse<ToolMotion>(s, kMotionNames, "--motion");
}

const char* to_string(ToolMotion m) noexcept {
  return core::enum_name(m, kMotionNames);
}

void ToolScriptOptions::validate() const {
  if (!(duration_s > 0.0)) throw std::invalid_argument("motion script: duration must be > 0");
  if (!(relocate_period_s > 0.0)) throw std::invalid_argument("--relocate-period must be > 0");
  if (!(relocate_step_m >= 0.0)) throw std::invalid_argument("--relocate-step must be >= 0");
  if (!(spiral_radius_m >= 0.0)) throw std::invalid_argument("--spiral-radius must be >= 0");
  if (!(spiral_hold_s >= 0.0)) throw std::invalid_argument("--spiral-hold must be >= 0");
  if (!std::isfinite(spiral_turns)) throw std::invalid_argument("--spiral-turns must be finite");
  for (const Eigen::Vector2d& d : relocate_offsets)
    if (!d.allFinite()) throw std::invalid_argument("motion script: non-finite relocate offset");
}

int tool_script_segment(const ToolScriptOptions& o, double t) noexcept {
  if (o.motion != ToolMotion::kRelocate) return 0;
  return static_cast<int>(std::max(0.0, t) / o.relocate_period_s) + (o.jump_at_start ? 1 : 0);
}

double tool_script_segment_length_s(const ToolScriptOptions& o) noexcept {
  return o.motion == ToolMotion::kRelocate ? o.relocate_period_s : o.duration_s + 1.0;
}

Eigen::Vector2d tool_script_offset(const ToolScriptOptions& o, double t) noexcept {
  switch (o.motion) {
    case ToolMotion::kStatic:
      return Eigen::Vector2d::Zero();
    case ToolMotion::kRelocate: {
      const int seg = tool_script_segment(o, t);
      if (seg == 0) return Eigen::Vector2d::Zero();
      return o.relocate_step_m * o.relocate_offsets[static_cast<std::size_t>((seg - 1) % 5)];
    }
    case ToolMotion::kSpiral: {
      const double T = std::max(1e-6, o.duration_s - 2.0 * o.spiral_hold_s);
      const double s = std::clamp((t - o.spiral_hold_s) / T, 0.0, 1.0);
      const double ang = 2.0 * kPi * o.spiral_turns * s;
      return o.spiral_radius_m * s * Eigen::Vector2d(std::cos(ang), std::sin(ang));
    }
  }
  return Eigen::Vector2d::Zero();
}

PlanarToolScript::PlanarToolScript(const ToolScriptOptions& s, const core::Mat4& T_base_view,
                                   double depth_m)
    : script(s) {
  p0 = core::transform_point(T_base_view, core::Vec3(0, 0, depth_m));
  core::Vec3 x = T_base_view.block<3, 1>(0, 0);
  x.z() = 0.0;
  e1 = x.normalized();
  e2 = core::Vec3::UnitZ().cross(e1);
}

core::Vec3 PlanarToolScript::at(double t) const noexcept {
  if (script.motion == ToolMotion::kStatic)
    return p0 + 0.03 * e1 - 0.02 * e2 + core::Vec3(0, 0, -0.02);
  const Eigen::Vector2d off = tool_script_offset(script, t);
  core::Vec3 p = p0 + off.x() * e1 + off.y() * e2;
  if (script.motion == ToolMotion::kRelocate)
    p.z() += tool_script_segment(script, t) % 2 == 1 ? -0.015 : 0.012;
  return p;
}

}  // namespace lapfov::sim
