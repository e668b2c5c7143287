#pragma once
// Phantom frames from a view that slides sideways (the tip moves in the image), without ground
// truth, as a camera would give them: shared by the front-end and inference tests and
// bench/bench_perception.
#include <stdexcept>
#include <vector>

#include "lapfov/control/ur5.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/sim/scenario.hpp"

namespace lapfov::test {

struct PhantomFrames {
  sim::PhantomSceneOptions options;
  control::Ur5Model ur5;
  sim::PhantomScene scene;
  core::PinholeCamera cam;
  std::vector<data::SourceFrame> frames;
};

inline PhantomFrames sliding_phantom_frames(int n, double rate_hz, double step_m = 0.0006) {
  PhantomFrames p;
  p.options.T_ee_cam = sim::default_T_ee_cam();
  p.scene = sim::make_phantom_scene(p.options, p.ur5);
  p.cam = p.options.camera();
  runtime::SimFrameSource render(p.scene, {}, p.cam, p.options.T_ee_cam, rate_hz, 1);
  p.frames.resize(static_cast<std::size_t>(n));
  const core::Mat4 T0 = p.scene.T_base_cam0 * core::inverse(p.options.T_ee_cam);
  for (int i = 0; i < n; ++i) {
    core::Mat4 T = T0;
    T(1, 3) += step_m * i;
    data::SourceFrame& f = p.frames[static_cast<std::size_t>(i)];
    if (!render.grab({i / rate_hz, T}, f)) throw std::runtime_error("phantom frame not rendered");
    f.rgb = f.rgb.clone();  // the renderer reuses its buffer
    f.clear_truth();        // a camera has no ground truth
  }
  return p;
}

}  // namespace lapfov::test
