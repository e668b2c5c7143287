// warp_check: warps frame m of a pose-logged sequence into frame n with a depth map (GT or a
// RoboDepth model) and the logged poses (paper Eq. (2)), and writes the photometric-error image
// and its mean. A lab runs it before training: with GT depth (or a trusted model) a correct
// hand-eye calibration T_ee_cam gives a near-zero error; a wrong one shows structured error.
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/app/tool_main.hpp"
#include "lapfov/core/se3.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/photometric.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/warp.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;

namespace {

constexpr char kAbout[] =
    R"(Warp frame M into frame N of a pose-logged sequence with depth D_N (GT or --depth-model)
and T_N->M = inv(T_base_cam_M) * T_base_cam_N, T_base_cam = T_base_ee * T_ee_cam (Eq. 2).
Writes OUT/target.png, source.png, warped.png, error.png (Eq. 4 error, turbo, 0..--max-error)
and OUT/warp_check.json with the mean error over valid pixels, next to the error without
warping. A mean far above the GT-depth level of a good calibration points at T_ee_cam.)";

cv::Mat tensor_rgb_to_bgr8(const torch::Tensor& t) {
  auto hwc = (t[0].permute({1, 2, 0}).clamp(0, 1) * 255.0).to(torch::kUInt8).contiguous();
  cv::Mat rgb(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3,
              hwc.data_ptr());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

struct Options {
  std::string data, seq, out, depth_src = "gt", model;
  int m = 0, n = 8;
  double max_error = 0.3, alpha = 0.85;
  std::vector<double> ee_cam_offset_m, sweep;
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("--data", o.data, "sequence file (HDF5)")->required()->check(CLI::ExistingFile);
  app.add_option("--sequence", o.seq, "sequence name (default: the first)");
  // --source, --target, --model: the former names (deploy's --source is a frame-source kind,
  // its --depth-model the same RoboDepth file).
  app.add_option("-m,--source-frame,--source", o.m, "source frame index M");
  app.add_option("-n,--target-frame,--target", o.n, "target frame index N");
  app.add_option("--depth", o.depth_src, "gt | model")->check(CLI::IsMember({"gt", "model"}));
  app.add_option("--depth-model,--model", o.model, "RoboDepth model for --depth model");
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--alpha", o.alpha, "SSIM weight of Eq. (4)");
  app.add_option("--max-error", o.max_error, "error at the top of the colour scale");
  app.add_option(
         "--ee-cam-offset", o.ee_cam_offset_m,
         "add this translation (x y z) [m] to T_ee_cam: what a calibration error looks like")
      ->expected(3);
  app.add_option("--scale-sweep", o.sweep,
                 "LO HI STEPS: also evaluate the error with the depth multiplied by STEPS factors "
                 "from LO to HI (OUT/scale_sweep.csv); with metric poses and a right depth the "
                 "minimum sits at 1")
      ->expected(3);
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"--data", "--depth-model"});
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kWrite, {"--out"});
}

// Frames M and N, the depth of N and the relative pose T_N->M.
struct Pair {
  std::string seq;
  lapfov::data::Frame fm, fn;
  Eigen::Matrix3d K;
  cv::Mat depth;
  Eigen::Matrix4d T_m_n;
};

Pair read_pair(const Options& o) {
  lapfov::data::SequenceFile file(o.data);
  Pair p;
  p.seq = o.seq.empty() ? file.names().at(0) : o.seq;
  const auto& meta = file.meta(p.seq);
  if (o.m < 0 || o.n < 0 || o.m >= meta.num_frames || o.n >= meta.num_frames)
    throw std::invalid_argument("frame index out of range [0, " + std::to_string(meta.num_frames) +
                                ")");
  if (o.depth_src == "model" && o.model.empty())
    throw std::invalid_argument("--depth model needs --depth-model");
  if (!o.sweep.empty() && !(o.sweep[0] > 0 && o.sweep[1] > o.sweep[0] && o.sweep[2] >= 2))
    throw std::invalid_argument("--scale-sweep needs 0 < LO < HI and STEPS >= 2");
  if (o.depth_src == "gt" && !meta.has_depth)
    throw std::invalid_argument(o.data + ": " + p.seq + ": no GT depth; use --depth model");
  fs::create_directories(o.out);
  p.fm = file.read_frame(p.seq, o.m, lapfov::data::FrameFields::image_only());
  p.fn = file.read_frame(p.seq, o.n);
  if (o.depth_src == "gt") {
    p.depth = p.fn.depth;
  } else {
    lp::DepthPredictor pred(o.model);
    p.depth = pred.predict(p.fn.image);
  }
  Eigen::Matrix4d T_ee_cam = meta.T_ee_cam;
  if (!o.ee_cam_offset_m.empty())
    T_ee_cam.topRightCorner<3, 1>() +=
        Eigen::Vector3d(o.ee_cam_offset_m[0], o.ee_cam_offset_m[1], o.ee_cam_offset_m[2]);
  const Eigen::Matrix4d T_base_cam_m = p.fm.T_base_ee * T_ee_cam,
                        T_base_cam_n = p.fn.T_base_ee * T_ee_cam;
  p.T_m_n = lapfov::core::inverse(T_base_cam_m) * T_base_cam_n;
  p.K = meta.K;
  return p;
}

// The warp of M into N with the depth of N and its Eq. (4) error.
struct Warp {
  torch::Tensor I_m, I_n, D, known, image, err, valid;
  double mean_err = 0, no_warp = 0, valid_share = 0;
};

Warp warp_pair(const Options& o, const Pair& p) {
  Warp r;
  r.I_m = lp::rgb_to_tensor(p.fm.image, p.fm.image.cols, p.fm.image.rows);
  r.I_n = lp::rgb_to_tensor(p.fn.image, p.fn.image.cols, p.fn.image.rows);
  cv::Mat d = p.depth.clone();
  r.D = torch::from_blob(d.data, {1, 1, d.rows, d.cols}, torch::kFloat32).clone();
  // GT depth 0 = unknown: those pixels are excluded.
  r.known = (r.D > 0).to(torch::kFloat32);
  const auto w =
      lp::warp_to_target(r.I_m, r.D.clamp_min(1e-4), lp::to_tensor(p.K), lp::to_tensor(p.T_m_n));
  r.image = w.image;
  r.err = lp::photometric_error(r.I_n, w.image, o.alpha);
  r.valid = w.valid * r.known;
  r.mean_err = ((r.err * r.valid).sum() / r.valid.sum().clamp_min(1.0)).item<double>();
  r.no_warp = lp::photometric_error(r.I_n, r.I_m, o.alpha).mean().item<double>();
  r.valid_share = r.valid.mean().item<double>();
  return r;
}

// Error against a global depth scale: how sharply this pair's poses fix the metric scale, over
// the whole valid image and inside the GT tip mask (when the file has one). Writes
// OUT/scale_sweep.csv and returns the scale of the lowest error.
double scale_sweep(const Options& o, const Pair& p, const Warp& wp) {
  double best_scale = 1.0;
  std::ofstream csv(o.out + "/scale_sweep.csv");
  csv << "scale,mean_error_valid,mean_error_tip\n";
  torch::Tensor tip;
  if (!p.fn.tip_mask.empty()) {
    cv::Mat tm;
    p.fn.tip_mask.convertTo(tm, CV_32F, 1.0 / 255.0);
    tip = torch::from_blob(tm.data, {1, 1, tm.rows, tm.cols}, torch::kFloat32).clone();
  }
  double best = 1e30;
  const int steps = static_cast<int>(o.sweep[2]);
  for (int k = 0; k < steps; ++k) {
    const double s = o.sweep[0] + (o.sweep[1] - o.sweep[0]) * k / (steps - 1);
    const auto ws = lp::warp_to_target(wp.I_m, (wp.D * s).clamp_min(1e-4), lp::to_tensor(p.K),
                                       lp::to_tensor(p.T_m_n));
    const auto es = lp::photometric_error(wp.I_n, ws.image, o.alpha);
    const auto vs = ws.valid * wp.known;
    const double ev = ((es * vs).sum() / vs.sum().clamp_min(1.0)).item<double>();
    double et = std::nan("");
    if (tip.defined() && (vs * tip).sum().item<double>() > 0)
      et = ((es * vs * tip).sum() / (vs * tip).sum()).item<double>();
    csv << s << "," << ev << "," << et << "\n";
    if (ev < best) best = ev, best_scale = s;
  }
  return best_scale;
}

void write_images(const Options& o, const Warp& wp) {
  cv::imwrite(o.out + "/target.png", tensor_rgb_to_bgr8(wp.I_n));
  cv::imwrite(o.out + "/source.png", tensor_rgb_to_bgr8(wp.I_m));
  cv::imwrite(o.out + "/warped.png", tensor_rgb_to_bgr8(wp.image * wp.valid));
  auto e =
      (wp.err * wp.valid / o.max_error).clamp(0, 1)[0][0].mul(255).to(torch::kUInt8).contiguous();
  cv::Mat e8(static_cast<int>(e.size(0)), static_cast<int>(e.size(1)), CV_8UC1, e.data_ptr());
  cv::Mat ec;
  cv::applyColorMap(e8, ec, cv::COLORMAP_TURBO);
  cv::imwrite(o.out + "/error.png", ec);
}

int run(const Options& o) {
  const Pair p = read_pair(o);
  torch::NoGradGuard ng;
  const Warp wp = warp_pair(o, p);
  const double baseline_m = p.T_m_n.topRightCorner<3, 1>().norm();
  const double best_scale = o.sweep.empty() ? 1.0 : scale_sweep(o, p, wp);
  write_images(o, wp);
  nlohmann::json j{{"data", o.data},
                   {"sequence", p.seq},
                   {"source_frame", o.m},
                   {"target_frame", o.n},
                   {"depth", o.depth_src},
                   {"model", o.model},
                   {"baseline_m", baseline_m},
                   {"mean_error_valid", wp.mean_err},
                   {"mean_error_without_warp", wp.no_warp},
                   {"valid_fraction", wp.valid_share},
                   {"alpha", o.alpha},
                   {"ee_cam_offset_m", o.ee_cam_offset_m}};
  if (!o.sweep.empty()) j["scale_sweep_best"] = best_scale;
  std::ofstream(o.out + "/warp_check.json") << j.dump(2) << "\n";
  std::cout << "warp_check: " << p.seq << " " << o.m << " -> " << o.n << " (baseline "
            << baseline_m * 1e3 << " mm): mean Eq.(4) error " << wp.mean_err << " on "
            << 100.0 * wp.valid_share << " % of pixels (without warping " << wp.no_warp << ")";
  if (!o.sweep.empty()) std::cout << "; lowest error at depth x " << best_scale;
  std::cout << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return lapfov::app::tool_main<Options>(argc, argv, {"warp_check", kAbout}, add_options, run);
}
