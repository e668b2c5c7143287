#include "lapfov/runtime/sim_source.hpp"

#include <algorithm>

#include "lapfov/sim/scenario.hpp"

namespace lapfov::runtime {

namespace {
sim::RenderOptions render_options(const core::PinholeCamera& camera) {
  sim::RenderOptions ro;
  ro.camera = camera;
  return ro;
}
}  // namespace

SimFrameSource::SimFrameSource(const sim::PhantomScene& scene, const sim::ToolScriptOptions& script,
                               const core::PinholeCamera& camera, const core::Mat4& T_ee_cam,
                               double rate_hz, unsigned seed)
    : scene_(scene),
      script_(script),
      camera_(camera),
      T_ee_cam_(T_ee_cam),
      rate_(rate_hz),
      seed_(seed),
      renderer_(render_options(camera)) {}

bool SimFrameSource::grab(const data::FrameRequest& req, data::SourceFrame& f) {
  const sim::ToolState tool = sim::phantom_tool_at(scene_, script_, req.t_s);
  const core::Mat4 T_base_cam = req.T_base_ee * T_ee_cam_;
  const core::Vec3 p =
      core::transform_point(core::inverse(T_base_cam), sim::tool_reference_point(tool));
  // A camera's auto-exposure keeps the tissue near the tip at a pleasant brightness.
  renderer_.mutable_options().exposure = sim::auto_exposure_for(std::clamp(p.z(), 0.03, 0.2));
  renderer_.render(scene_.phantom, &tool, T_base_cam, seed_ * 100003ull + frame_, out_);
  f.clear_truth();
  f.rgb = out_.image;
  f.gt_depth = out_.depth;
  f.gt_tip_mask = out_.tip_mask;
  f.true_depth_m = p.z();
  f.index = frame_++;
  f.segment = 0;
  f.stamp_s = req.t_s;
  return true;
}

}  // namespace lapfov::runtime
