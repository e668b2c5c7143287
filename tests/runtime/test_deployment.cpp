// Deployment end to end in-process: the rendered source with ground-truth perception on the
// simulated UR5 (no models needed), the typed config's parsing and refusals, the sim source.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "lapfov/control/ur5.hpp"
#include "lapfov/planning/field_stop.hpp"
#include "lapfov/runtime/deployment.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/sim/renderer.hpp"
#include "lapfov/sim/scenario.hpp"

using namespace lapfov;

TEST(DeployConfig, ParsesOnceAndRefusesInconsistentRuns) {
  EXPECT_EQ(runtime::parse_source_kind("hdf5"), runtime::SourceKind::kHdf5);
  EXPECT_EQ(runtime::parse_backend_kind("udp"), runtime::BackendKind::kUdp);
  EXPECT_EQ(runtime::parse_perception_mode("gt"), runtime::MaskSource::kGroundTruth);
  EXPECT_THROW(runtime::parse_source_kind("camera0"), std::invalid_argument);
  EXPECT_STREQ(runtime::to_string(runtime::SourceKind::kFolder), "folder");
  EXPECT_EQ(planning::parse_tip_rule("distal"), planning::TipRule::kDistal);
  EXPECT_THROW(planning::parse_tip_rule("tip"), std::invalid_argument);
  runtime::DeployConfig c;
  EXPECT_NO_THROW(c.validate());
  EXPECT_EQ(c.limits.stale_after_s, runtime::kDeployStaleAfterS);
  c.source = runtime::SourceKind::kVideo;
  EXPECT_THROW(c.validate(), std::invalid_argument);  // no --input
  c.input = "clip.mp4";
  c.backend = runtime::BackendKind::kUrScript;
  EXPECT_THROW(c.validate(), std::invalid_argument);  // a recording never drives a robot
  c.backend = runtime::BackendKind::kSim;
  c.masks = runtime::MaskSource::kGroundTruth;
  EXPECT_THROW(c.validate(), std::invalid_argument);  // a video has no ground truth
  runtime::DeployConfig r;
  r.rate_hz = 200;
  EXPECT_THROW(r.validate(), std::invalid_argument);
  // A live camera: parsed by name, never drives a robot, needs --input, runs in wall time.
  runtime::DeployConfig cam;
  cam.source = runtime::parse_source_kind("camera");
  EXPECT_EQ(cam.source, runtime::SourceKind::kCamera);
  EXPECT_STREQ(runtime::to_string(cam.source), "camera");
  EXPECT_TRUE(cam.live_camera());
  EXPECT_FALSE(cam.recorded());
  EXPECT_TRUE(cam.dry_run());                           // with the default backend (sim) too
  EXPECT_THROW(cam.validate(), std::invalid_argument);  // no --input
  cam.input = "0";
  EXPECT_NO_THROW(cam.validate());
  cam.backend = runtime::BackendKind::kUrScript;
  EXPECT_THROW(cam.validate(), std::invalid_argument);  // an arm needs the camera's calibration
  cam.calibration = data::Calibration{};
  EXPECT_NO_THROW(cam.validate());
  EXPECT_FALSE(cam.dry_run());  // a live camera with a UR arm closes the loop
  cam.calibration.reset();
  cam.backend = runtime::BackendKind::kSim;
  cam.time_scale = 0.5;
  EXPECT_THROW(cam.validate(), std::invalid_argument);  // wall time
  cam.time_scale = 1.0;
  cam.depth = runtime::DepthSource::kGroundTruth;
  EXPECT_THROW(cam.validate(), std::invalid_argument);  // a camera has no ground truth
  // The simulated clock: by name, for the simulator and recordings, not for anything that runs
  // in wall time (a live camera, a UR arm) nor with a time scale.
  EXPECT_EQ(runtime::parse_clock_kind("simulated"), runtime::ClockKind::kSimulated);
  EXPECT_STREQ(runtime::to_string(runtime::ClockKind::kWall), "wall");
  EXPECT_THROW(runtime::parse_clock_kind("sim"), std::invalid_argument);
  cam.depth = runtime::DepthSource::kModel;
  cam.clock = runtime::ClockKind::kSimulated;
  EXPECT_THROW(cam.validate(), std::invalid_argument);
  runtime::DeployConfig sim;
  sim.clock = runtime::ClockKind::kSimulated;
  EXPECT_NO_THROW(sim.validate());
  sim.time_scale = 2.0;
  EXPECT_THROW(sim.validate(), std::invalid_argument);
  sim.time_scale = 1.0;
  sim.backend = runtime::BackendKind::kUrScript;
  EXPECT_THROW(sim.validate(), std::invalid_argument);
  // The run's length is bounded (every tick's record is preallocated), and so is the field-stop
  // fit (planning::kMaxFieldStopFrames).
  runtime::DeployConfig len;
  len.duration_s = 150000.0 / len.rate_hz;
  EXPECT_NO_THROW(len.validate());
  len.duration_s = 150001.0 / len.rate_hz;
  EXPECT_THROW(len.validate(), std::invalid_argument);
  len.duration_s = std::numeric_limits<double>::infinity();
  EXPECT_THROW(len.validate(), std::invalid_argument);
  runtime::DeployConfig fs;
  fs.tip_rule = planning::TipRule::kDistal;
  fs.field_stop_frames = planning::kMaxFieldStopFrames;
  EXPECT_NO_THROW(fs.validate());
  fs.field_stop_frames = planning::kMaxFieldStopFrames + 1;
  EXPECT_THROW(fs.validate(), std::invalid_argument);
  fs.field_stop_frames = -1;
  EXPECT_THROW(fs.validate(), std::invalid_argument);
}

TEST(SimFrameSource, RendersFromTheRequestedPoseWithTruth) {
  sim::PhantomSceneOptions so;
  so.T_ee_cam = sim::default_T_ee_cam();
  const control::Ur5Model ur5;
  const sim::PhantomScene scene = sim::make_phantom_scene(so, ur5);
  runtime::SimFrameSource src(scene, {}, so.camera(), so.T_ee_cam, 15.0, 1);
  EXPECT_FALSE(src.recorded());
  EXPECT_EQ(src.frame_size(), cv::Size(320, 256));
  data::SourceFrame f;
  data::FrameRequest req{0.0, scene.T_base_cam0 * core::inverse(so.T_ee_cam)};
  ASSERT_TRUE(src.grab(req, f));
  EXPECT_EQ(f.rgb.type(), CV_8UC3);
  EXPECT_GT(cv::countNonZero(f.gt_tip_mask), 20);
  EXPECT_NEAR(f.true_depth_m, so.start_depth_m, 0.01);  // the start view's tip depth
  EXPECT_EQ(f.index, 0);
  ASSERT_TRUE(src.grab(req, f));
  EXPECT_EQ(f.index, 1);
}

TEST(Deployment, ClosesTheLoopOnTheSimulatorWithGroundTruthPerception) {
  runtime::DeployConfig c;
  c.masks = runtime::MaskSource::kGroundTruth;
  c.script.motion = sim::ToolMotion::kStatic;
  c.duration_s = 6.0;
  runtime::Deployment dep(c);
  EXPECT_STREQ(dep.backend_name(), "sim");
  EXPECT_TRUE(dep.has_truth());
  long calls = 0;
  const runtime::RunLog log = dep.run([&](long, long total) {
    ++calls;
    EXPECT_EQ(total, c.ticks());
  });
  ASSERT_EQ(static_cast<long>(log.ticks.size()), c.ticks());
  EXPECT_GT(calls, 0);
  EXPECT_GT(log.frames.size(), 0u);
  EXPECT_EQ(log.stop_reason, "duration");
  // Latest-frame policy: every frame slot of the robot clock up to the last frame taken was
  // either processed or counted as dropped (how many were processed depends on the machine's
  // load in wall time, so only the bookkeeping is checked here).
  EXPECT_EQ(log.camera_frames, static_cast<long>(log.frames.size()) + log.missed_frames);
  EXPECT_LE(log.camera_frames, std::lround(c.duration_s * c.camera_rate_hz) + 1);
  EXPECT_EQ(log.safety_fault, "none");
  // The errors are the simulator's truth (how fast they fall depends on the machine's load in
  // wall time: the closed loop is checked on the simulated clock, below).
  EXPECT_TRUE(std::isfinite(log.ticks.back().true_depth));
  EXPECT_TRUE(std::isfinite(log.ticks.back().err_px.norm()));
  const nlohmann::json s = runtime::deploy_summary_json(dep, log);
  EXPECT_EQ(s["source"], "sim");
  EXPECT_EQ(s["control"]["ticks"].get<long>(), c.ticks());
  EXPECT_LT(s["max_rcm_error_m"].get<double>(), 1e-3);
  const std::string md = runtime::deploy_report_markdown(dep, log, s);
  EXPECT_NE(md.find("# deploy report"), std::string::npos);
}

TEST(Deployment, SimulatedClockTakesEveryFrameOnePeriodLateAndRepeatsTheRunExactly) {
  runtime::DeployConfig c;
  c.masks = runtime::MaskSource::kGroundTruth;
  c.script.motion = sim::ToolMotion::kStatic;
  c.duration_s = 6.0;
  c.clock = runtime::ClockKind::kSimulated;
  runtime::RunLog log[2];
  for (runtime::RunLog& l : log) {
    runtime::Deployment dep(c);
    l = dep.run();
  }
  const runtime::RunLog& a = log[0];
  ASSERT_EQ(static_cast<long>(a.ticks.size()), c.ticks());
  EXPECT_EQ(a.stop_reason, "duration");
  // Every frame of the 15 Hz camera was processed, none dropped, the loop never paced late.
  const long frames =
      static_cast<long>(std::floor((a.ticks.back().t + 1e-9) * c.camera_rate_hz)) + 1;
  EXPECT_EQ(frames, 90);  // 0 .. 5.992 s
  EXPECT_EQ(static_cast<long>(a.frames.size()), frames);
  EXPECT_EQ(a.camera_frames, frames);
  EXPECT_EQ(a.missed_frames, 0);
  // Frame j is taken at the first tick at or after j / 15 s and steers the servo from the tick
  // frame j + 1 is taken: the frame in use at time t is the second newest due by t.
  for (const runtime::TickRecord& r : a.ticks) {
    const long due = static_cast<long>(std::floor((r.t + 1e-9) * c.camera_rate_hz)) + 1;
    ASSERT_EQ(static_cast<long>(r.frame), due - 1) << "t = " << r.t;
    if (r.frame > 0) {
      const double taken = a.frames[r.frame - 1].t_capture_s;
      EXPECT_NEAR(r.age, r.t - taken, 1e-12);
      EXPECT_GE(r.age, 1.0 / c.camera_rate_hz - 1.0 / c.rate_hz);
      EXPECT_LE(r.age, 2.0 / c.camera_rate_hz);
    }
  }
  // The loop closes on the true tool point.
  const double e0 = a.ticks.front().err_px.norm(), e1 = a.ticks.back().err_px.norm();
  EXPECT_LT(e1, 0.05 * e0) << e0 << " -> " << e1;
  // The same run again, tick for tick and frame for frame: every column of both logs as deploy
  // writes them, but the compute times (tick_us, the *_ms latencies).
  auto same_rows = [](const std::vector<std::string>& cols, auto row_of, const auto& xs,
                      const auto& ys) {
    ASSERT_EQ(xs.size(), ys.size());
    std::vector<double> x, y;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      row_of(xs[k], x);
      row_of(ys[k], y);
      ASSERT_EQ(x.size(), cols.size());
      for (std::size_t i = 0; i < cols.size(); ++i) {
        if (cols[i] == "tick_us" || cols[i].find("_ms") != std::string::npos) continue;
        ASSERT_TRUE(x[i] == y[i] || (std::isnan(x[i]) && std::isnan(y[i])))
            << cols[i] << " at row " << k << ": " << x[i] << " vs " << y[i];
      }
    }
  };
  same_rows(
      runtime::tick_log_columns(true),
      [](const runtime::TickRecord& r, std::vector<double>& row) {
        runtime::tick_log_row(r, true, row);
      },
      a.ticks, log[1].ticks);
  same_rows(runtime::frame_log_columns(), runtime::frame_log_row, a.frames, log[1].frames);
  for (const runtime::FrameStat& f : a.frames) ASSERT_TRUE(f.tip_found);  // the still tool
}

// --field-stop on the simulator, whose renderer draws a circular field stop (radius 0.52 of the
// width, centred): fitted on the first frames, reported, and only with the distal rule.
TEST(Deployment, FieldStopIsFittedOnTheFirstFramesAndReported) {
  runtime::DeployConfig c;
  c.masks = runtime::MaskSource::kGroundTruth;
  c.script.motion = sim::ToolMotion::kStatic;
  c.clock = runtime::ClockKind::kSimulated;
  c.duration_s = 1.0;
  c.tip_rule = planning::TipRule::kDistal;
  c.field_stop_frames = 4;
  runtime::Deployment dep(c);
  const runtime::RunLog log = dep.run();
  ASSERT_TRUE(log.field_stop_fitted);
  ASSERT_TRUE(log.field_stop);
  EXPECT_NEAR(log.field_stop->radius_px, sim::RenderOptions{}.field_stop_radius * c.image_width,
              3.0);
  EXPECT_NEAR(log.field_stop->centre_px.x, (c.image_width - 1) / 2.0, 2.0);
  EXPECT_NEAR(log.field_stop->centre_px.y, (c.image_height - 1) / 2.0, 2.0);
  const nlohmann::json s = runtime::deploy_summary_json(dep, log);
  EXPECT_NEAR(s["perception"]["field_stop"]["radius_px"].get<double>(), log.field_stop->radius_px,
              1e-9);
  EXPECT_NE(
      runtime::deploy_report_markdown(dep, log, s).find("| field stop (tip entries) | circle"),
      std::string::npos);
  c.field_stop_frames = 100;  // more frames than the run has
  runtime::Deployment short_run(c);
  const runtime::RunLog none = short_run.run();
  EXPECT_FALSE(none.field_stop_fitted);
  EXPECT_EQ(runtime::deploy_summary_json(short_run, none)["perception"]["field_stop"],
            "not fitted: fewer than 100 frames");
  c.tip_rule = planning::TipRule::kCentroid;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

TEST(Deployment, MissingOrWrongRecordingIsAnErrorNamingIt) {
  runtime::DeployConfig c;
  c.source = runtime::SourceKind::kHdf5;
  c.masks = runtime::MaskSource::kGroundTruth;
  c.input = "no/such/recording.h5";
  try {
    runtime::Deployment dep(c);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/recording.h5: no such file"), std::string::npos)
        << e.what();
  }
}

TEST(Deployment, MissingModelIsAOneLineError) {
  runtime::DeployConfig c;
  c.seg_model = "no/such/model.pt";
  try {
    runtime::Deployment dep(c);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/model.pt"), std::string::npos);
  }
}

// The depth network beside the segmenter by default and after it with sequential_depth (deploy
// --sequential-depth): the run says which ran, and both find the tip with a finite depth.
TEST(Deployment, SequentialDepthRunsTheNetworkAfterTheSegmenterAndSaysSo) {
  for (const bool sequential : {false, true}) {
    runtime::DeployConfig c;
    c.seg_model = LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt";
    c.depth_model = LAPFOV_SOURCE_DIR "/weights/robodepth_phantom.pt";
    c.script.motion = sim::ToolMotion::kStatic;
    c.duration_s = 2.0;
    c.sequential_depth = sequential;
    runtime::Deployment dep(c);
    const runtime::RunLog log = dep.run();
    EXPECT_EQ(log.depth_beside_segmenter, !sequential);
    const nlohmann::json s = runtime::deploy_summary_json(dep, log);
    EXPECT_EQ(s["perception"]["depth_network"],
              sequential ? "after the segmenter" : "beside the segmenter");
    const auto found = std::count_if(log.frames.begin(), log.frames.end(), [](const auto& f) {
      return std::isfinite(f.depth_m) && f.depth_m > 0.0;
    });
    EXPECT_GT(found, 0) << (sequential ? "sequential" : "concurrent");
  }
  runtime::DeployConfig gt;
  gt.masks = runtime::MaskSource::kGroundTruth;
  gt.duration_s = 1.0;
  runtime::Deployment dep(gt);
  const runtime::RunLog log = dep.run();
  EXPECT_FALSE(log.depth_beside_segmenter);
  EXPECT_EQ(runtime::deploy_summary_json(dep, log)["perception"]["depth_network"],
            "none (ground-truth depth)");
}
