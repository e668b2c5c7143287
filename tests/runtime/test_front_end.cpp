// A front end's own camera and robot link around the deploy pipeline (runtime::FrontEnd, the
// ROS node's seam): data::PushedCamera's latest-frame policy, timeout and end; Deployment fed
// pushed phantom frames measures each processed frame exactly as a TipStep over the same frames,
// reports it through RunHooks::frame_done and commands the front end's arm within the limits.
#include <gtest/gtest.h>

#include <algorithm>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>
#include <vector>

#include "lapfov/control/ur5.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/pushed_camera.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/runtime/deployment.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/runtime/tip_step.hpp"
#include "lapfov/sim/scenario.hpp"
#include "phantom_frames.hpp"

using namespace lapfov;

namespace {

data::SourceFrame solid(cv::Size size, int value) {
  data::SourceFrame f;
  f.rgb = cv::Mat(size, CV_8UC3, cv::Scalar::all(value));
  return f;
}

}  // namespace

TEST(PushedCamera, KeepsTheLatestFrameCountsDropsAndEnds) {
  data::PushedCamera cam({40, 30}, 30.0, "pushed test", 0.05);
  EXPECT_FALSE(cam.recorded());
  EXPECT_EQ(cam.frame_size(), cv::Size(40, 30));
  data::SourceFrame out;
  EXPECT_FALSE(cam.grab({}, out));  // nothing pushed: a timeout, counted as an error
  EXPECT_EQ(cam.stats().errors, 1);
  EXPECT_TRUE(cam.stats().connected);
  data::SourceFrame f = solid({40, 30}, 10);
  f.stamp_s = 12.5;
  f.has_pose = true;
  f.T_base_ee(0, 3) = 0.3;
  cam.push(f);
  cam.push(solid({40, 30}, 20));  // replaces the first before anyone grabbed it
  ASSERT_TRUE(cam.grab({}, out));
  EXPECT_EQ(out.index, 1);
  EXPECT_EQ(out.rgb.at<cv::Vec3b>(0, 0)[0], 20);
  EXPECT_FALSE(out.has_pose);
  EXPECT_TRUE(std::isfinite(out.stamp_s));  // NaN stamp: stamped at the push
  EXPECT_FALSE(cam.grab({}, out));          // the same frame is never delivered twice
  cam.push(f);
  ASSERT_TRUE(cam.grab({}, out));
  EXPECT_EQ(out.index, 2);
  EXPECT_EQ(out.stamp_s, 12.5);
  EXPECT_TRUE(out.has_pose);
  EXPECT_EQ(out.T_base_ee(0, 3), 0.3);
  EXPECT_THROW(cam.push(solid({41, 30}, 0)), data::DataError);  // another size
  data::SourceFrame gray;
  gray.rgb = cv::Mat(30, 40, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(cam.push(gray), data::DataError);
  const data::CameraStats s = cam.stats();
  EXPECT_EQ(s.captured, 3);
  EXPECT_EQ(s.delivered, 2);
  EXPECT_EQ(s.dropped, 1);
  // A waiting grab wakes up at close, and the camera stays closed.
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    cam.close("stream ended");
  });
  data::PushedCamera slow({40, 30}, 30.0, "slow", 5.0);
  std::thread closer2([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    slow.close("stream ended");
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(slow.grab({}, out));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  closer.join();
  closer2.join();
  EXPECT_FALSE(cam.stats().connected);
  EXPECT_EQ(cam.stats().last_error, "stream ended");
  cam.push(f);
  EXPECT_FALSE(cam.grab({}, out));
  EXPECT_THROW(data::PushedCamera({0, 30}, 30.0, "x"), data::DataError);
  EXPECT_THROW(data::PushedCamera({40, 30}, 0.0, "x"), data::DataError);
}

TEST(FrontEnd, RefusesASourceThatIsNotACamera) {
  runtime::DeployConfig c;
  runtime::FrontEnd fe;
  fe.camera = std::make_unique<data::PushedCamera>(cv::Size(320, 256), 15.0, "pushed");
  EXPECT_THROW(runtime::Deployment(c, std::move(fe)), std::invalid_argument);
  c.source = runtime::SourceKind::kCamera;
  c.input = "pushed";
  EXPECT_THROW(runtime::Deployment(c, runtime::FrontEnd{}), std::invalid_argument);
}

// An arm of its own without the camera's calibration, and a calibration for another frame size,
// are refused before anything runs.
TEST(FrontEnd, RefusesAnArmWithoutCalibrationAndACalibrationOfAnotherSize) {
  runtime::DeployConfig c;
  c.source = runtime::SourceKind::kCamera;
  c.input = "pushed";
  c.seg_model = LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt";
  c.depth_model = LAPFOV_SOURCE_DIR "/weights/robodepth_phantom.pt";
  auto front = [](bool arm) {
    runtime::FrontEnd fe;
    fe.camera = std::make_unique<data::PushedCamera>(cv::Size(320, 256), 15.0, "pushed");
    if (arm) fe.backend = std::make_unique<robot::SimRobot>(robot::SimRobotOptions{});
    return fe;
  };
  try {
    runtime::Deployment(c, front(true));
    ADD_FAILURE() << "an arm without calibration was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs the camera's calibration"), std::string::npos)
        << e.what();
  }
  c.calibration = data::Calibration{};
  c.calibration->image_width = 640;
  c.calibration->image_height = 512;
  try {
    runtime::Deployment(c, front(false));
    ADD_FAILURE() << "a 640x512 calibration for 320x256 frames was accepted";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("--calibration is for 640x512 frames, the camera "
                                         "delivers 320x256"),
              std::string::npos)
        << e.what();
  }
}

// Phantom frames pushed at the camera rate from a moving view; the run measures the frames it
// processes exactly as TipStep does over the same frames, and drives the front end's arm.
TEST(FrontEnd, PushedFramesGiveTheTipStepsTipsAndLimitedCommands) {
  const int n = 24;
  const test::PhantomFrames p = test::sliding_phantom_frames(n, 15.0);
  const sim::PhantomSceneOptions& so = p.options;
  const control::Ur5Model& ur5 = p.ur5;
  const sim::PhantomScene& scene = p.scene;
  const core::PinholeCamera& cam = p.cam;
  const std::vector<data::SourceFrame>& frames = p.frames;

  runtime::DeployConfig c;
  c.source = runtime::SourceKind::kCamera;
  c.input = "pushed phantom";
  c.seg_model = LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt";
  c.depth_model = LAPFOV_SOURCE_DIR "/weights/robodepth_phantom.pt";
  c.duration_s = 30.0;  // ends with the stream
  c.calibration = data::Calibration{};
  c.calibration->K = cam.K();
  c.calibration->T_ee_cam = so.T_ee_cam;
  robot::SimRobotOptions ro;
  ro.ur5 = ur5;
  ro.q0_rad = scene.q0;
  ro.T_ee_cam = so.T_ee_cam;
  ro.p_base_trocar = scene.scope_trocar;
  runtime::FrontEnd fe;
  auto pushed =
      std::make_unique<data::PushedCamera>(cv::Size(cam.width, cam.height), 15.0, "pushed phantom");
  data::PushedCamera* camera = pushed.get();
  fe.camera = std::move(pushed);
  fe.backend = std::make_unique<robot::SimRobot>(ro);
  runtime::Deployment dep(c, std::move(fe));
  EXPECT_STREQ(dep.backend_name(), "sim");
  EXPECT_TRUE(dep.scene_note().empty());  // the front end's arm is driven
  EXPECT_TRUE(dep.drives_robot());        // though the configuration alone reads as dry
  EXPECT_TRUE(c.dry_run());

  // At most 15 Hz, and each frame only once the previous one was taken (waiting up to 60 s):
  // however loaded the machine, perception sees every frame (dropping is tested above).
  std::thread feeder([&] {
    long pushed_frames = 0;
    for (const data::SourceFrame& f : frames) {
      data::SourceFrame g = f;
      g.stamp_s = NAN;
      camera->push(g);
      ++pushed_frames;
      std::this_thread::sleep_for(std::chrono::microseconds(1000000 / 15));
      for (int i = 0; i < 60000 && camera->stats().delivered < pushed_frames; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    camera->close("end of the pushed frames");
  });
  std::vector<runtime::FrameStat> seen;
  runtime::RunHooks hooks;
  hooks.frame_done = [&](const runtime::FrameStat& st) { seen.push_back(st); };
  const runtime::RunLog log = dep.run(hooks);
  feeder.join();
  EXPECT_EQ(log.camera_end, "end of the pushed frames");
  EXPECT_EQ(log.stop_reason, "camera stream ended");
  const nlohmann::json summary = runtime::deploy_summary_json(dep, log);
  EXPECT_FALSE(summary["dry_run"].get<bool>());
  EXPECT_EQ(summary["closed_loop"], "yes");
  ASSERT_EQ(seen.size(), log.frames.size());
  const auto taken = std::count_if(
      seen.begin(), seen.end(), [](const runtime::FrameStat& st) { return st.source_frame >= 0; });
  ASSERT_EQ(taken, n);  // every pushed frame, once

  // The same frames, in the same order, through a TipStep with deploy's options.
  perception::SegmentationModel seg = perception::SegmentationModel::load(c.seg_model);
  perception::DepthPredictor depth(c.depth_model);
  runtime::TipStep step(
      runtime::TipStepOptions::online(c.tip_gate_px, cv::Size(cam.width, cam.height)), &seg,
      &depth);
  int compared = 0;
  for (const runtime::FrameStat& st : seen) {
    if (st.source_frame < 0) continue;  // a camera error (no frame)
    ASSERT_LT(st.source_frame, n);
    const runtime::TipResult r = step.process(frames[static_cast<std::size_t>(st.source_frame)]);
    EXPECT_EQ(st.fault, 0) << "frame " << st.source_frame;
    ASSERT_EQ(r.found, st.tip_found) << "frame " << st.source_frame;
    if (r.found) {
      EXPECT_NEAR(r.px.x, st.tip_u_px, 1e-6);
      EXPECT_NEAR(r.px.y, st.tip_v_px, 1e-6);
      EXPECT_NEAR(r.depth_m, st.depth_m, 1e-6);
      ++compared;
    }
    EXPECT_NEAR(st.target_u_px, cam.cx, 1e-9);  // the fixed target: the image centre
    EXPECT_NEAR(st.target_v_px, cam.cy, 1e-9);
  }
  EXPECT_GE(compared, 4);
  // The arm was commanded, within the limits.
  double vmax = 0.0;
  for (const runtime::TickRecord& r : log.ticks) vmax = std::max(vmax, r.cmd.head<3>().norm());
  EXPECT_GT(vmax, 0.0);
  EXPECT_LE(vmax, c.limits.max_linear_speed_mps + 1e-9);
  EXPECT_EQ(log.safety_fault, "none");
}
