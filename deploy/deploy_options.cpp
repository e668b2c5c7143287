#include "deploy_options.hpp"

#include <stdexcept>

#include <CLI/CLI.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/option_rows.hpp"
#include "lapfov/data/pose_import.hpp"

namespace lapfov::deploy {

namespace rt = lapfov::runtime;

rt::DeployConfig to_deploy_config(const DeployOptions& o) {
  rt::DeployConfig c = o.c;
  c.source = rt::parse_source_kind(o.source);
  c.backend = rt::parse_backend_kind(o.backend);
  c.masks = rt::parse_perception_mode(o.perception);
  c.depth = rt::parse_depth_source(o.depth_source);
  c.depth_rule = rt::parse_depth_rule(o.depth_rule);
  c.tip_rule = lapfov::planning::parse_tip_rule(o.tip_mode);
  c.clock = rt::parse_clock_kind(o.clock);
  static_cast<rt::LoopSettings&>(c) = o;
  c.script.motion = lapfov::sim::parse_tool_motion(o.motion);
  if (!o.target_px.empty()) {
    if (o.target_px.size() != 2) throw std::invalid_argument("--target-px needs 2 values (u v)");
    c.target_px = Eigen::Vector2d(o.target_px[0], o.target_px[1]);
  }
  lapfov::control::ServoModel m;
  lapfov::deploy::apply_servo_options(o, m);
  c.gains = m.gains;
  c.orientation = m.orientation;
  c.jacobian = m.jacobian;
  for (const std::string& spec : o.inject) c.inject.push_back(rt::parse_fault(spec));
  if (!o.calibration.empty()) c.calibration = lapfov::data::read_calibration_yaml(o.calibration);
  return c;
}

void add_deploy_options(CLI::App& app, DeployOptions& o) {
  rt::DeployConfig& c = o.c;
  lapfov::app::add_option_rows(
      app,
      {{"--source", &o.source,
        "camera: sim (rendered phantom, closed loop) | video | folder | hdf5 (recorded: the robot "
        "is not driven) | camera (live, --duration s of wall time; dry run)"},
       {"--input", &c.input,
        "video file / image folder / HDF5 sequence file; camera: device index, /dev/videoN or "
        "GStreamer pipeline"},
       {"--calibration", &o.calibration,
        "camera: calibration YAML (K, dist, T_ee_cam; docs/formats.md), needed with --backend "
        "urscript"},
       {"--sequence", &c.sequence, "hdf5: sequence name (default: the first)"},
       {"--backend", &o.backend,
        "robot: sim (UR5 kinematics) | urscript (UR real-time interface) | udp (send "
        "measurements to a ROS-side controller; robot not driven)"},
       {"--perception", &o.perception,
        "models (segmenter + RoboDepth) | gt (ground-truth tip mask and depth: sim, hdf5)"},
       {"--seg-model", &c.seg_model, "segmenter TorchScript (+ .json card)"},
       {"--depth-model", &c.depth_model, "depth TorchScript (+ .json card)"},
       {"--threads", &c.threads, "LibTorch intra-op threads"},
       {"--sequential-depth", &c.sequential_depth,
        "run the depth network after the segmenter instead of beside it on a second thread "
        "(perception then keeps one core busy, not two; frames without a tip skip depth)"},
       {"--depth-source", &o.depth_source,
        "with --perception models: model (RoboDepth) | gt (segmenter tip, ground-truth depth "
        "map: sim, hdf5)"},
       {"--tip-gate", &c.tip_gate_px,
        "tip tracking gate [px]: use the mask component nearest the last tip if within this "
        "distance (else reject the frame); 0 = largest component every frame"},
       {"--tip-mode", &o.tip_mode,
        "tip point of the mask component, as build_heatmap --tip-mode: largest (its centroid: "
        "tip masks) | distal (its far end from where it enters the image: whole-instrument "
        "masks)"},
       {"--field-stop", &c.field_stop_frames,
        "with --tip-mode distal: fit the video's circular field stop on the first N frames and "
        "measure where instruments enter from it (build_heatmap --field-stop); 0 = the image "
        "border"},
       {"--motion", &o.motion, "sim tool script: static|relocate|spiral"},
       {"--duration", &c.duration_s, "simulated/control time [s]"},
       {"--clock", &o.clock,
        "wall (control period in wall time over --time-scale; perception skips frames it falls "
        "behind on) | simulated (sim and recorded sources: the loop waits for perception at every "
        "frame time, each measurement applied when the next frame is taken; the same run however "
        "loaded the machine)"},
       {"--out", &o.out_dir, "output directory"},
       {"--video", &c.video_out, "annotated MJPG video (.avi) to write; empty = none"},
       {"--quiet", &o.quiet, "no progress output"},
       {"--inject", &o.inject,
        "fault to inject, KIND@TIME[:DURATION] [s of robot time] (repeatable): camera-freeze | "
        "camera-disconnect | perception-exception | nan-tip | inf-depth | segment-all | "
        "link-drop | clock-back (DURATION = the jump) | protective-stop | udp-burst (--backend "
        "udp); docs/deploy.md"}});
  lapfov::deploy::add_sim_camera_options(
      app, {c.seed, c.camera_rate_hz, c.start_depth_m, c.hfov_deg, c.image_width, c.image_height,
            c.insertion_m, c.time_scale});
  app.add_option("--heatmap", c.heatmap,
                 "heatmap HDF5 (build_heatmap): targets from the view generator");
  app.add_option("--target-px", o.target_px, "fixed target pixel u v [px] (default: image centre)")
      ->expected(2);
  app.add_option("--depth-rule", o.depth_rule,
                 "fixed (servo to --target-depth) | interval (no depth error inside [lo, hi])");
  lapfov::deploy::add_servo_options(app, o);
  lapfov::deploy::add_ur_options(app, c.ur_host, c.ur_port, c.speedl_time_s);
  lapfov::app::add_option_rows(app, {{"--udp-host", &c.udp_host, "udp: controller IPv4 address"},
                                     {"--udp-port", &c.udp_port, "udp: controller port"}});
  lapfov::app::mark_paths(
      app, lapfov::app::PathRole::kRead,
      {"--calibration", "--input", "--seg-model", "--depth-model", "--heatmap"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out", "--video"});
}

}  // namespace lapfov::deploy
