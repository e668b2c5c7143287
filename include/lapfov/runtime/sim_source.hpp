#pragma once
// The rendered camera of `deploy --source sim` (SPEC §9): each frame is rendered from the robot's
// current camera pose, with the instrument where its script puts it at that time, plus the
// renderer's exact ground truth (depth, tip mask, the tool point's depth).
#include <cstdint>

#include "lapfov/data/frame_source.hpp"
#include "lapfov/sim/phantom_scene.hpp"
#include "lapfov/sim/renderer.hpp"

namespace lapfov::runtime {

class SimFrameSource final : public data::FrameSource {
 public:
  /// `scene` must outlive the source. `seed` varies the sensor noise frame to frame.
  SimFrameSource(const sim::PhantomScene& scene, const sim::ToolScriptOptions& script,
                 const core::PinholeCamera& camera, const core::Mat4& T_ee_cam, double rate_hz,
                 unsigned seed);
  bool grab(const data::FrameRequest& req, data::SourceFrame& out) override;
  double nominal_rate_hz() const override { return rate_; }
  long frame_count() const override { return -1; }
  cv::Size frame_size() const override { return {camera_.width, camera_.height}; }
  bool recorded() const override { return false; }
  std::string describe() const override { return "rendered phantom"; }

 private:
  const sim::PhantomScene& scene_;
  sim::ToolScriptOptions script_;
  core::PinholeCamera camera_;
  core::Mat4 T_ee_cam_;
  double rate_;
  unsigned seed_;
  long frame_ = 0;
  sim::Renderer renderer_;
  sim::RenderOutput out_;
};

}  // namespace lapfov::runtime
