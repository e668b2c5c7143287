// core::pivot_path by its identities: every pose sees through the trocar, consecutive camera
// centres are one step apart, the insertion stays within its amplitude, an anchored path starts
// at the given camera, and a seed gives the same path.
#include <gtest/gtest.h>

#include "lapfov/core/rcm.hpp"

namespace lapfov::core {
namespace {

struct PathFixture {
  Vec3 trocar{0.4, 0.1, 0.2}, dir = Vec3(0.2, -0.1, -1.0).normalized(), x_hint = Vec3::UnitX();
  double L0 = 0.09;
  PivotPathOptions opt;
  PathFixture() {
    opt.frames = 60;
    opt.step_m = 0.001;
    opt.pivot_amplitude = 0.1;
    opt.insertion_amplitude_m = 0.01;
  }
  std::vector<Mat4> path(unsigned seed) const {
    std::mt19937_64 rng(seed);
    return pivot_path(trocar, dir, L0, x_hint, opt, rng);
  }
};

TEST(PivotPath, ThroughTheTrocarInOneMillimetreSteps) {
  PathFixture p;
  for (bool anchored : {false, true}) {
    p.opt.anchored = anchored;
    const std::vector<Mat4> poses = p.path(4);
    ASSERT_EQ(poses.size(), 60u);
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const RcmState r = rcm_state(poses[i], p.trocar);
      EXPECT_LT(r.error_m.norm(), 1e-12) << i;
      const double L = -r.insertion_m;  // the trocar is behind the lens
      EXPECT_LE(std::abs(L - p.L0), (anchored ? 2 : 1) * p.opt.insertion_amplitude_m + 1e-12);
      if (i == 0) continue;
      const double step =
          (poses[i].topRightCorner<3, 1>() - poses[i - 1].topRightCorner<3, 1>()).norm();
      EXPECT_GE(step, p.opt.step_m) << i;
      EXPECT_LT(step, p.opt.step_m * 1.02) << i;  // the walk's fine resolution
    }
  }
}

TEST(PivotPath, AnchoredStartsAtTheGivenCameraAndASeedRepeats) {
  PathFixture p;
  p.opt.anchored = true;
  const Mat4 start = camera_through_trocar(p.trocar, p.dir, p.L0, p.x_hint);
  const std::vector<Mat4> a = p.path(9), b = p.path(9), c = p.path(10);
  EXPECT_LT((a[0] - start).norm(), 1e-12);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  EXPECT_GT((a.back() - c.back()).norm(), 1e-4);
  p.opt.anchored = false;  // the phantom's sequences: the path's own start, not the given one
  EXPECT_GT((p.path(9)[0] - start).norm(), 1e-6);
}

}  // namespace
}  // namespace lapfov::core
