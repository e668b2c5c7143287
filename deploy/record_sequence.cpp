// record_sequence: pose-logged recording on the robot (SPEC §4, §5's RoboDepth protocol). Drives
// the scope through its trocar in ~1 mm stops and writes a frame at each, or follows an arm moved
// by hand; every frame gets the flange pose interpolated at its capture time. The output is a
// lapfov.sequence/1 file written frame by frame: killed part-way, it keeps every frame reported.
#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "lapfov/app/option_rows.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/data/pose_import.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/robot/sim_robot.hpp"
#include "lapfov/robot/ur_realtime.hpp"
#include "lapfov/runtime/recorder.hpp"
#include "lapfov/runtime/sim_source.hpp"
#include "lapfov/sim/phantom_scene.hpp"
#include "lapfov/sim/scenario.hpp"
#include "servo_report.hpp"

namespace rt = lapfov::runtime;
using lapfov::core::Mat4;
using lapfov::core::Vec3;

namespace {

constexpr char kAbout[] =
    R"(record_sequence: a pose-logged sequence recorded on the robot (SPEC §4).
drive: the arm moves the scope through its trocar along a smooth random path (pivot and
insertion, the RoboDepth protocol), stopping every --step-mm; at each stop the first frame
captured after the arm settled is written. follow: nothing is commanded (move the arm by hand,
e.g. UR freedrive); every frame (or every --min-step-mm of camera travel) is written. Each frame
gets the flange pose interpolated at its capture time. The file is written frame by frame and
stays readable if the recording is killed. Units SI unless a flag says mm/deg/px.)";

constexpr double kDeg = M_PI / 180.0;

struct Options {
  std::string mode = "drive", source = "sim", input, calibration, backend = "sim";
  std::string out, name = "rec000", tool_seg_model;
  std::string ur_host = "127.0.0.1";
  int ur_port = 30003;
  double speedl_time_s = 0.1;
  int rate_hz = 125;
  int frames = 120;
  double step_mm = 1.0, pivot_deg = 6.0, insertion_mm = 10.0;
  unsigned path_seed = 1, seed = 3;
  double move_speed = 0.01, stop_timeout = 5.0, duration = 30.0, min_step_mm = 0.0;
  bool truth = false, quiet = false, keep_distortion = false;
  double camera_rate = 30.0, start_depth = 0.10, hfov_deg = 70.0, insertion = 0.08;
  int image_width = 320, image_height = 256;
  double time_scale = 1.0;
  lapfov::control::SafetyLimits limits;
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("--mode", o.mode, "drive | follow")->check(CLI::IsMember({"drive", "follow"}));
  app.add_option("--source", o.source, "sim (rendered phantom) | camera")
      ->check(CLI::IsMember({"sim", "camera"}));
  app.add_option("--input", o.input, "camera: device index, /dev/videoN or a GStreamer pipeline");
  app.add_option("--calibration", o.calibration,
                 "calibration YAML (K, dist, image_size, T_ee_cam; docs/formats.md); required "
                 "with --source camera; with sim it is what the file records (the renderer keeps "
                 "its exact camera)");
  app.add_option("--backend", o.backend, "sim | urscript")
      ->check(CLI::IsMember({"sim", "urscript"}));
  lapfov::deploy::add_ur_options(app, o.ur_host, o.ur_port, o.speedl_time_s);
  app.add_option("--rate", o.rate_hz, "control rate [Hz]")->check(CLI::IsMember({125, 500}));
  app.add_option("--out", o.out, "sequence file (HDF5) to write")->required();
  lapfov::app::add_option_rows(
      app, {{"--name", &o.name, "sequence name in the file"},
            {"--frames", &o.frames, "drive: stops (= frames) on the path"},
            {"--step-mm", &o.step_mm, "drive: camera travel between stops [mm]"},
            {"--pivot-deg", &o.pivot_deg, "drive: largest pivot away from the start view [deg]"},
            {"--insertion-mm", &o.insertion_mm, "drive: largest change of insertion [mm]"},
            {"--path-seed", &o.path_seed, "drive: seed of the path"},
            {"--move-speed", &o.move_speed, "drive: flange cruise speed between stops [m/s]"},
            {"--stop-timeout", &o.stop_timeout, "drive: a stop not reached by then fails [s]"},
            {"--duration", &o.duration, "follow: recording time [s]"},
            {"--min-step-mm", &o.min_step_mm,
             "follow: camera travel between written frames [mm] (0 = every frame)"},
            {"--keep-distortion", &o.keep_distortion,
             "write the frames as captured, with the calibration's dist (default: undistorted onto "
             "the same K, no dist recorded: what train_robodepth needs)"},
            {"--tool-seg-model", &o.tool_seg_model,
             "whole-instrument segmenter (e.g. weights/seg_tool_phantom.pt, or one trained on your "
             "frames): writes its masks as /tool_mask, which train_robodepth --tool-weight "
             "(configs/robodepth_cpu.yaml) needs"},
            {"--truth", &o.truth, "sim: also write the rendered depth and tip mask"}});
  lapfov::deploy::add_sim_camera_options(
      app, {o.seed, o.camera_rate, o.start_depth, o.hfov_deg, o.image_width, o.image_height,
            o.insertion, o.time_scale});
  lapfov::deploy::add_safety_options(app, o.limits);
  app.add_flag("--quiet", o.quiet, "no per-frame lines");
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--calibration", "--tool-seg-model"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

int run(const Options& o) {
  const std::atomic<int>& stop_signal = lapfov::deploy::install_stop_signals();
  lapfov::deploy::validate_safety_options(o.limits);
  rt::RecordConfig c;
  c.mode = rt::parse_record_mode(o.mode);
  c.out = o.out;
  c.sequence = o.name;
  c.limits = o.limits;
  c.path.frames = o.frames;
  c.path.step_m = o.step_mm * 1e-3;
  c.path.pivot_amplitude = std::tan(o.pivot_deg * kDeg);
  c.path.insertion_amplitude_m = o.insertion_mm * 1e-3;
  c.path_seed = o.path_seed;
  c.move_speed_mps = o.move_speed;
  c.stop_timeout_s = o.stop_timeout;
  c.duration_s = o.duration;
  c.min_step_m = o.min_step_mm * 1e-3;
  c.truth = o.truth;
  c.undistort = !o.keep_distortion;
  c.time_scale = o.time_scale;
  const double dt = 1.0 / o.rate_hz;
  const bool sim = o.source == "sim";
  if (!sim && o.calibration.empty())
    throw std::invalid_argument("--source camera needs --calibration (K, dist, T_ee_cam)");
  if (!sim && o.input.empty()) throw std::invalid_argument("--source camera needs --input");
  if (o.truth && !sim) throw std::invalid_argument("--truth needs --source sim");
  std::optional<lapfov::perception::SegmentationModel> tool_seg;  // before the arm is touched
  if (!o.tool_seg_model.empty()) {
    lapfov::perception::set_inference_threads(1);  // the other core is the control thread's
    tool_seg.emplace(lapfov::perception::SegmentationModel::load(o.tool_seg_model));
  }

  // The calibration, then a live camera (its frame size is the size K applies to when the
  // calibration gives none). Follow mode can record the views for calibrate_hand_eye: a
  // camera-only file will do.
  std::optional<lapfov::data::Calibration> cal;
  if (!o.calibration.empty())
    cal = lapfov::data::read_calibration_yaml(o.calibration, o.mode == "drive");
  std::unique_ptr<lapfov::data::LiveCamera> camera;
  if (!sim) camera = lapfov::data::open_camera(o.input, lapfov::data::CameraOptions{});

  // The camera the file records: the calibration, or the renderer's own.
  const auto true_cam =
      lapfov::core::PinholeCamera::from_hfov(o.image_width, o.image_height, o.hfov_deg * kDeg);
  c.camera = true_cam;
  c.T_ee_cam = lapfov::sim::default_T_ee_cam();
  if (cal) {
    const cv::Size size = sim ? cv::Size(o.image_width, o.image_height) : camera->frame_size();
    c.camera = lapfov::core::PinholeCamera::from_K(
        cal->K, cal->image_width ? cal->image_width : size.width,
        cal->image_height ? cal->image_height : size.height);
    c.dist = cal->dist;
    c.T_ee_cam = cal->T_ee_cam;
    if (!cal->has_T_ee_cam)
      std::cerr << "record_sequence: " << o.calibration
                << " has no T_ee_cam: the file records the identity (views for "
                   "calibrate_hand_eye, which reads only the flange poses)\n";
  }

  // The robot, and the scene (sim) or camera.
  std::unique_ptr<lapfov::sim::PhantomScene> scene;
  std::unique_ptr<lapfov::data::FrameSource> source;
  std::unique_ptr<lapfov::robot::RobotBackend> backend;
  lapfov::robot::RobotState s0;
  if (sim) {
    lapfov::sim::PhantomSceneOptions so;
    so.seed = o.seed;
    so.image_width = o.image_width;
    so.image_height = o.image_height;
    so.hfov_rad = o.hfov_deg * kDeg;
    so.start_depth_m = o.start_depth;
    so.T_ee_cam = lapfov::sim::default_T_ee_cam();  // the scope as built; c.T_ee_cam as calibrated
    scene = std::make_unique<lapfov::sim::PhantomScene>(lapfov::sim::make_phantom_scene(so, c.ur5));
  }
  if (o.backend == "sim") {
    if (!sim) throw std::invalid_argument("--backend sim needs --source sim (its rendered camera)");
    lapfov::robot::SimRobotOptions ro;
    ro.ur5 = c.ur5;
    ro.q0_rad = scene->q0;
    ro.period_s = dt;
    ro.T_ee_cam = lapfov::sim::default_T_ee_cam();
    ro.p_base_trocar = scene->scope_trocar;
    backend = std::make_unique<lapfov::robot::SimRobot>(ro);
  } else {
    backend =
        std::make_unique<lapfov::robot::UrScriptRobot>(lapfov::robot::UrScriptOptions::for_loop(
            o.ur_host, o.ur_port, dt, o.speedl_time_s, o.limits.max_linear_accel_mps2, c.ur5));
  }
  if (const lapfov::robot::BackendStatus st = lapfov::robot::read_first_state(*backend, s0);
      st != lapfov::robot::BackendStatus::kOk)
    throw std::runtime_error(std::string("no state from the ") + backend->name() +
                             " robot: " + lapfov::robot::to_string(st));
  const Mat4 T_base_cam0 = s0.T_base_ee * lapfov::sim::default_T_ee_cam();
  if (sim) {
    // The phantom is placed in front of the arm where it stands (urscript: its actual pose).
    if (o.backend != "sim")
      lapfov::sim::move_scene(*scene, T_base_cam0 * lapfov::core::inverse(scene->T_base_cam0));
    // The trocar where a rig puts it: on the (calibrated) camera axis, as far behind the lens as
    // the scope is inserted.
    const double inserted = (T_base_cam0.topRightCorner<3, 1>() - scene->scope_trocar).norm();
    c.p_base_trocar =
        lapfov::core::transform_point(s0.T_base_ee * c.T_ee_cam, Vec3(0, 0, -inserted));
    lapfov::sim::ToolScriptOptions still;
    still.motion = lapfov::sim::ToolMotion::kStatic;
    source = std::make_unique<rt::SimFrameSource>(
        *scene, still, true_cam, lapfov::sim::default_T_ee_cam(), o.camera_rate, o.seed);
  } else {
    source = std::move(camera);
    c.p_base_trocar =
        lapfov::core::transform_point(s0.T_base_ee * c.T_ee_cam, Vec3(0, 0, -o.insertion));
  }

  rt::Recorder recorder(c, *source, *backend, tool_seg ? &*tool_seg : nullptr);
  rt::RecordHooks hooks;
  hooks.stop = &stop_signal;
  if (!o.quiet)
    hooks.frame_written = [](int k, int planned) {
      std::cout << "record_sequence: frame " << k;
      if (planned > 0) std::cout << "/" << planned;
      std::cout << " written" << std::endl;
    };
  std::cerr << "record_sequence: " << o.mode << ", source " << o.source << ", backend " << o.backend
            << " -> " << o.out << "\n";
  const rt::RecordSummary s = recorder.run(hooks);
  nlohmann::json j;
  j["file"] = o.out;
  j["sequence"] = o.name;
  j["mode"] = o.mode;
  j["frames"] = s.frames;
  j["frames_seen"] = s.frames_seen;
  j["ticks"] = s.ticks;
  j["duration_s"] = s.duration_s;
  j["max_rcm_error_m"] = s.max_rcm_error_m;
  j["max_linear_speed_mps"] = s.max_linear_speed_mps;
  j["max_pose_gap_s"] = s.max_pose_gap_s;
  j["max_path_error_m"] = s.max_path_error_m;
  j["stop_reason"] = s.stop_reason;
  std::ofstream(o.out + ".json") << j.dump(2) << "\n";
  std::cerr << "record_sequence: " << s.frames << " frames in " << s.duration_s
            << " s of robot time, max RCM error " << s.max_rcm_error_m * 1e3 << " mm, "
            << s.stop_reason << " -> " << o.out << "\n";
  if (s.stop_request != 0) return 128 + s.stop_request;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"record_sequence", kAbout}, add_options, run);
}
