// runtime::Recorder on the simulator (SimRobot + the rendered phantom): the drive protocol's
// frames sit at the path's stops with the robot's own poses, the RCM holds, follow mode commands
// nothing; and interpolate_pose by its identities.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "../common/run_tool.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/runtime/recorder.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/sim/phantom_scene.hpp"
#include "lapfov/sim/scenario.hpp"

namespace lapfov::testing {
namespace {

using core::Mat4;
using core::Vec3;

class RecorderTest : public DirTest {
 protected:
  RecorderTest() : DirTest("lapfov_rt_recorder_") {}
  void SetUp() override {
    DirTest::SetUp();
    sim::PhantomSceneOptions so;
    so.start_depth_m = 0.10;
    so.T_ee_cam = sim::default_T_ee_cam();
    scene_ = std::make_unique<sim::PhantomScene>(sim::make_phantom_scene(so, cfg_.ur5));
    robot::SimRobotOptions ro;
    ro.q0_rad = scene_->q0;
    ro.T_ee_cam = so.T_ee_cam;
    ro.p_base_trocar = scene_->scope_trocar;
    robot_ = std::make_unique<robot::SimRobot>(ro);
    sim::ToolScriptOptions still;
    still.motion = sim::ToolMotion::kStatic;
    source_ = std::make_unique<runtime::SimFrameSource>(*scene_, still, so.camera(), so.T_ee_cam,
                                                        30.0, 1);
    cfg_.out = p("rec.h5");
    cfg_.camera = so.camera();
    cfg_.T_ee_cam = so.T_ee_cam;
    cfg_.p_base_trocar = scene_->scope_trocar;
    cfg_.path.frames = 8;
    cfg_.path.pivot_amplitude = 0.1;
    cfg_.path.insertion_amplitude_m = 0.01;
    cfg_.truth = true;
    cfg_.time_scale = 20.0;
  }
  Mat4 pose() const { return control::ur5_forward(cfg_.ur5, robot_->q_rad()); }
  runtime::RecordConfig cfg_;
  std::unique_ptr<sim::PhantomScene> scene_;
  std::unique_ptr<robot::SimRobot> robot_;
  std::unique_ptr<runtime::SimFrameSource> source_;
};

TEST_F(RecorderTest, DriveWritesOneFramePerStopWithTheRobotsPoseAndKeepsTheRcm) {
  const Mat4 T_ee0 = pose();
  runtime::Recorder rec(cfg_, *source_, *robot_);
  int reported = 0;
  runtime::RecordHooks hooks;
  hooks.frame_written = [&](int k, int planned) {
    reported = k;
    EXPECT_EQ(planned, 8);
  };
  const runtime::RecordSummary s = rec.run(hooks);
  EXPECT_EQ(s.stop_reason, "path done");
  EXPECT_EQ(s.frames, 8);
  EXPECT_EQ(reported, 8);
  EXPECT_LT(s.max_rcm_error_m, 1e-4);
  EXPECT_LE(s.max_linear_speed_mps, cfg_.move_speed_mps + 1e-9);
  EXPECT_LT(s.max_path_error_m, 2 * cfg_.settle_m + 1e-4);

  // The stops of the same path, from the same start.
  const Mat4 T_cam0 = T_ee0 * cfg_.T_ee_cam;
  const Vec3 axis = T_cam0.topRightCorner<3, 1>() - cfg_.p_base_trocar;
  std::mt19937_64 rng(cfg_.path_seed);
  core::PivotPathOptions anchored = cfg_.path;
  anchored.anchored = true;
  const std::vector<Mat4> stops = core::pivot_path(
      cfg_.p_base_trocar, axis.normalized(), axis.norm(), T_cam0.block<3, 1>(0, 0), anchored, rng);
  // The first stop is where the arm stood: the recording starts without a jump.
  EXPECT_LT((stops[0].topRightCorner<3, 1>() - T_cam0.topRightCorner<3, 1>()).norm(), 1e-9);
  const data::SequenceFile f(cfg_.out);
  const data::SequenceMeta& m = f.meta("rec000");
  ASSERT_EQ(m.num_frames, 8);
  EXPECT_FALSE(m.recovered);
  EXPECT_TRUE(m.has_depth && m.has_tip_mask);
  double prev_t = -1;
  for (int i = 0; i < 8; ++i) {
    const data::Frame fr = f.read_frame("rec000", i);
    const Mat4 T_cam = fr.T_base_ee * cfg_.T_ee_cam;
    EXPECT_LT((T_cam.topRightCorner<3, 1>() - stops[i].topRightCorner<3, 1>()).norm(), 3e-4)
        << "frame " << i;
    EXPECT_LT(core::rcm_state(T_cam, cfg_.p_base_trocar).error_m.norm(), 1e-4);
    EXPECT_GT(fr.timestamp_s, prev_t);
    prev_t = fr.timestamp_s;
    // The picture agrees with the recorded pose: the tool tip, projected through it, lands on
    // the rendered tip mask (a pose from another stop is >= 1 mm away, ~2 px at this depth).
    const auto uv = cfg_.camera.project(core::transform_point(
        core::inverse(T_cam), scene_->tool0.tip_base + 0.5 * scene_->tool0.geometry.jaw_length_m *
                                                           scene_->tool0.axis_base));
    ASSERT_TRUE(uv.has_value());
    cv::Mat near_tip;
    cv::dilate(fr.tip_mask, near_tip, cv::Mat::ones(3, 3, CV_8U));
    EXPECT_GT(near_tip.at<uint8_t>(static_cast<int>(std::lround(uv->y())),
                                   static_cast<int>(std::lround(uv->x()))),
              0)
        << "frame " << i;
  }
  // At rest at the end: the arm is where the last frame was taken.
  EXPECT_LT(
      (pose().topRightCorner<3, 1>() - f.read_frame("rec000", 7).T_base_ee.topRightCorner<3, 1>())
          .norm(),
      3e-4);
}

TEST_F(RecorderTest, FollowCommandsNothingAndWritesFramesForItsDuration) {
  cfg_.mode = runtime::RecordMode::kFollow;
  cfg_.duration_s = 1.0;
  cfg_.time_scale = 2.0;
  const Mat4 T_ee0 = pose();
  runtime::Recorder rec(cfg_, *source_, *robot_);
  const runtime::RecordSummary s = rec.run();
  EXPECT_EQ(s.stop_reason, "duration");
  // The rendered camera runs at 30 Hz of robot time: at most one frame per period. How many of
  // them the loop takes in its 0.5 s of wall time depends on the machine, so only one is asked.
  EXPECT_GE(s.frames, 1);
  EXPECT_LE(s.frames, 31);
  EXPECT_LE(s.frames, s.frames_seen);
  EXPECT_EQ(s.max_linear_speed_mps, 0.0);
  EXPECT_EQ((pose() - T_ee0).norm(), 0.0);
  const data::SequenceFile f(cfg_.out);
  EXPECT_EQ(f.meta("rec000").num_frames, s.frames);
  for (const Mat4& T : f.poses("rec000")) EXPECT_LT((T - T_ee0).norm(), 1e-12);
}

TEST_F(RecorderTest, AStopRequestEndsTheRecordingWithTheFileClosed) {
  std::atomic<int> stop{0};
  runtime::RecordHooks hooks;
  hooks.stop = &stop;
  hooks.frame_written = [&](int k, int) {
    if (k == 3) stop = 15;
  };
  cfg_.path.frames = 50;
  runtime::Recorder rec(cfg_, *source_, *robot_);
  const runtime::RecordSummary s = rec.run(hooks);
  EXPECT_EQ(s.stop_reason, "stop request");
  EXPECT_EQ(s.stop_request, 15);
  const data::SequenceFile f(cfg_.out);
  EXPECT_FALSE(f.meta("rec000").recovered);
  EXPECT_EQ(f.meta("rec000").num_frames, s.frames);
  EXPECT_GE(s.frames, 3);
}

TEST_F(RecorderTest, BadSettingsAreRefusedBeforeTheFileIsCreated) {
  auto refused = [&](runtime::RecordConfig c, const std::string& part) {
    try {
      runtime::Recorder rec(c, *source_, *robot_);
      ADD_FAILURE() << "accepted: " << part;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(c.out)) << part;
  };
  runtime::RecordConfig c = cfg_;
  c.path.frames = 1;
  refused(c, "--frames");
  c = cfg_;
  c.path.step_m = 0.05;
  refused(c, "--step-mm");
  c = cfg_;
  c.move_speed_mps = 1.0;
  refused(c, "--move-speed");
  c = cfg_;
  c.camera = core::PinholeCamera::from_hfov(640, 480, 1.2);
  refused(c, "640x480");
}

TEST_F(RecorderTest, DistortedFramesAreUndistortedOntoTheSameKUnlessKept) {
  cfg_.mode = runtime::RecordMode::kFollow;
  cfg_.duration_s = 0.2;
  cfg_.dist = {-0.2, 0.05, 0.0, 0.0, 0.0};
  runtime::Recorder(cfg_, *source_, *robot_).run();
  const data::SequenceFile u(cfg_.out);
  EXPECT_TRUE(u.meta("rec000").dist.empty());
  EXPECT_LT((u.meta("rec000").K - cfg_.camera.K()).norm(), 1e-12);
  // The undistorted frames are the raw ones remapped: they differ, and the tip is still there.
  cfg_.undistort = false;
  cfg_.out = p("raw.h5");
  runtime::Recorder(cfg_, *source_, *robot_).run();
  const data::SequenceFile r(cfg_.out);
  EXPECT_EQ(r.meta("rec000").dist, cfg_.dist);
  const cv::Mat a = u.read_frame("rec000", 0).tip_mask, b = r.read_frame("rec000", 0).tip_mask;
  EXPECT_GT(cv::norm(a, b, cv::NORM_L1), 0.0);
  EXPECT_GT(cv::countNonZero(a), 0);
}

TEST(InterpolatePose, IdentitiesAtSamplesBetweenAndOutside) {
  const Mat4 A = Mat4::Identity();
  const Mat4 B = core::make_transform(core::exp_so3(Vec3(0, 0, 0.2)), Vec3(0.01, 0.0, 0.0));
  const double t[2] = {1.0, 2.0};
  const Mat4 T[2] = {A, B};
  double gap = -1;
  EXPECT_LT((runtime::interpolate_pose(t, T, 2, 1.0, &gap) - A).norm(), 1e-12);
  EXPECT_EQ(gap, 0.0);
  EXPECT_LT((runtime::interpolate_pose(t, T, 2, 2.0, &gap) - B).norm(), 1e-12);
  const Mat4 mid = runtime::interpolate_pose(t, T, 2, 1.5, &gap);
  EXPECT_NEAR(gap, 0.5, 1e-12);
  EXPECT_LT((mid - core::interpolate(A, B, 0.5)).norm(), 1e-12);
  EXPECT_NEAR(core::rotation_angle(mid.topLeftCorner<3, 3>()), 0.1, 1e-12);
  EXPECT_LT((runtime::interpolate_pose(t, T, 2, 5.0, &gap) - B).norm(), 1e-12);  // clamped
  EXPECT_NEAR(gap, 3.0, 1e-12);
}

}  // namespace
}  // namespace lapfov::testing
