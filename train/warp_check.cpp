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
#include "lapfov/core/se3.hpp"
#include "lapfov/data/sequence.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/photometric.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/warp.hpp"

namespace fs = std::filesystem;
namespace lp = lapfov::perception;

namespace {

cv::Mat tensor_rgb_to_bgr8(const torch::Tensor& t) {
  auto hwc = (t[0].permute({1, 2, 0}).clamp(0, 1) * 255.0).to(torch::kUInt8).contiguous();
  cv::Mat rgb(static_cast<int>(hwc.size(0)), static_cast<int>(hwc.size(1)), CV_8UC3,
              hwc.data_ptr());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Warp frame M into frame N of a pose-logged sequence with depth D_N (GT or --model) and\n"
      "T_N->M = inv(T_base_cam_M) * T_base_cam_N, T_base_cam = T_base_ee * T_ee_cam (Eq. 2).\n"
      "Writes OUT/target.png, source.png, warped.png, error.png (Eq. 4 error, turbo, "
      "0..--max-error)\n"
      "and OUT/warp_check.json with the mean error over valid pixels, next to the error without\n"
      "warping. A mean far above the GT-depth level of a good calibration points at T_ee_cam.",
      "warp_check"};
  lapfov::app::add_config_option(app);
  std::string data, seq, out, depth_src = "gt", model;
  int m = 0, n = 8;
  double max_error = 0.3, alpha = 0.85;
  std::vector<double> ee_cam_offset_m, sweep;
  app.add_option("--data", data, "sequence file (HDF5)")->required()->check(CLI::ExistingFile);
  app.add_option("--sequence", seq, "sequence name (default: the first)");
  app.add_option("-m,--source", m, "source frame index M")->capture_default_str();
  app.add_option("-n,--target", n, "target frame index N")->capture_default_str();
  app.add_option("--depth", depth_src, "gt | model")
      ->check(CLI::IsMember({"gt", "model"}))
      ->capture_default_str();
  app.add_option("--model", model, "RoboDepth model for --depth model");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--alpha", alpha, "SSIM weight of Eq. (4)")->capture_default_str();
  app.add_option("--max-error", max_error, "error at the top of the colour scale")
      ->capture_default_str();
  app.add_option(
         "--ee-cam-offset", ee_cam_offset_m,
         "add this translation (x y z) [m] to T_ee_cam: what a calibration error looks like")
      ->expected(3);
  app.add_option("--scale-sweep", sweep,
                 "LO HI STEPS: also evaluate the error with the depth multiplied by STEPS factors "
                 "from LO to HI (OUT/scale_sweep.csv); with metric poses and a right depth the "
                 "minimum sits at 1")
      ->expected(3);

  return lapfov::app::run_main(app, argc, argv, [&]() {
    lapfov::data::SequenceFile file(data);
    if (seq.empty()) seq = file.names().at(0);
    const auto& meta = file.meta(seq);
    if (m < 0 || n < 0 || m >= meta.num_frames || n >= meta.num_frames)
      throw std::invalid_argument("frame index out of range [0, " +
                                  std::to_string(meta.num_frames) + ")");
    if (depth_src == "model" && model.empty())
      throw std::invalid_argument("--depth model needs --model");
    if (!sweep.empty() && !(sweep[0] > 0 && sweep[1] > sweep[0] && sweep[2] >= 2))
      throw std::invalid_argument("--scale-sweep needs 0 < LO < HI and STEPS >= 2");
    if (depth_src == "gt" && !meta.has_depth)
      throw std::invalid_argument(data + ": " + seq + ": no GT depth; use --depth model");
    fs::create_directories(out);
    const auto fm = file.read_frame(seq, m, lapfov::data::FrameFields::image_only()),
               fn = file.read_frame(seq, n);
    cv::Mat depth;
    if (depth_src == "gt") {
      depth = fn.depth;
    } else {
      lp::DepthPredictor pred(model);
      depth = pred.predict(fn.image);
    }
    Eigen::Matrix4d T_ee_cam = meta.T_ee_cam;
    if (!ee_cam_offset_m.empty())
      T_ee_cam.topRightCorner<3, 1>() +=
          Eigen::Vector3d(ee_cam_offset_m[0], ee_cam_offset_m[1], ee_cam_offset_m[2]);
    const Eigen::Matrix4d T_base_cam_m = fm.T_base_ee * T_ee_cam,
                          T_base_cam_n = fn.T_base_ee * T_ee_cam;
    const Eigen::Matrix4d T_m_n = lapfov::core::inverse(T_base_cam_m) * T_base_cam_n;

    torch::NoGradGuard ng;
    const auto I_m = lp::rgb_to_tensor(fm.image, fm.image.cols, fm.image.rows),
               I_n = lp::rgb_to_tensor(fn.image, fn.image.cols, fn.image.rows);
    cv::Mat d = depth.clone();
    const auto D = torch::from_blob(d.data, {1, 1, d.rows, d.cols}, torch::kFloat32).clone();
    // GT depth 0 = unknown: those pixels are excluded.
    const auto known = (D > 0).to(torch::kFloat32);
    const auto w =
        lp::warp_to_target(I_m, D.clamp_min(1e-4), lp::to_tensor(meta.K), lp::to_tensor(T_m_n));
    const auto err = lp::photometric_error(I_n, w.image, alpha);
    const auto valid = w.valid * known;
    const double mean_err = ((err * valid).sum() / valid.sum().clamp_min(1.0)).item<double>();
    const double no_warp = lp::photometric_error(I_n, I_m, alpha).mean().item<double>();
    const double valid_share = valid.mean().item<double>();
    const double baseline_m = T_m_n.topRightCorner<3, 1>().norm();

    // Error against a global depth scale: how sharply this pair's poses fix the metric scale,
    // over the whole valid image and inside the GT tip mask (when the file has one).
    double best_scale = 1.0;
    if (!sweep.empty()) {
      std::ofstream csv(out + "/scale_sweep.csv");
      csv << "scale,mean_error_valid,mean_error_tip\n";
      torch::Tensor tip;
      if (!fn.tip_mask.empty()) {
        cv::Mat tm;
        fn.tip_mask.convertTo(tm, CV_32F, 1.0 / 255.0);
        tip = torch::from_blob(tm.data, {1, 1, tm.rows, tm.cols}, torch::kFloat32).clone();
      }
      double best = 1e30;
      const int steps = static_cast<int>(sweep[2]);
      for (int k = 0; k < steps; ++k) {
        const double s = sweep[0] + (sweep[1] - sweep[0]) * k / (steps - 1);
        const auto ws = lp::warp_to_target(I_m, (D * s).clamp_min(1e-4), lp::to_tensor(meta.K),
                                           lp::to_tensor(T_m_n));
        const auto es = lp::photometric_error(I_n, ws.image, alpha);
        const auto vs = ws.valid * known;
        const double ev = ((es * vs).sum() / vs.sum().clamp_min(1.0)).item<double>();
        double et = std::nan("");
        if (tip.defined() && (vs * tip).sum().item<double>() > 0)
          et = ((es * vs * tip).sum() / (vs * tip).sum()).item<double>();
        csv << s << "," << ev << "," << et << "\n";
        if (ev < best) best = ev, best_scale = s;
      }
    }

    cv::imwrite(out + "/target.png", tensor_rgb_to_bgr8(I_n));
    cv::imwrite(out + "/source.png", tensor_rgb_to_bgr8(I_m));
    cv::imwrite(out + "/warped.png", tensor_rgb_to_bgr8(w.image * valid));
    auto e = (err * valid / max_error).clamp(0, 1)[0][0].mul(255).to(torch::kUInt8).contiguous();
    cv::Mat e8(static_cast<int>(e.size(0)), static_cast<int>(e.size(1)), CV_8UC1, e.data_ptr());
    cv::Mat ec;
    cv::applyColorMap(e8, ec, cv::COLORMAP_TURBO);
    cv::imwrite(out + "/error.png", ec);
    nlohmann::json j{{"data", data},
                     {"sequence", seq},
                     {"source_frame", m},
                     {"target_frame", n},
                     {"depth", depth_src},
                     {"model", model},
                     {"baseline_m", baseline_m},
                     {"mean_error_valid", mean_err},
                     {"mean_error_without_warp", no_warp},
                     {"valid_fraction", valid_share},
                     {"alpha", alpha},
                     {"ee_cam_offset_m", ee_cam_offset_m}};
    if (!sweep.empty()) j["scale_sweep_best"] = best_scale;
    std::ofstream(out + "/warp_check.json") << j.dump(2) << "\n";
    std::cout << "warp_check: " << seq << " " << m << " -> " << n << " (baseline "
              << baseline_m * 1e3 << " mm): mean Eq.(4) error " << mean_err << " on "
              << 100.0 * valid_share << " % of pixels (without warping " << no_warp << ")";
    if (!sweep.empty()) std::cout << "; lowest error at depth x " << best_scale;
    std::cout << "\n";
    return 0;
  });
}
