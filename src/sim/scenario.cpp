#include "lapfov/sim/scenario.hpp"

#include <algorithm>
#include <cmath>

#include "lapfov/core/rcm.hpp"
#include "lapfov/core/se3.hpp"

namespace lapfov::sim {

using core::Mat3;
using core::Mat4;
using core::Vec3;

Eigen::Matrix4d default_T_ee_cam() {
  const Mat3 R = core::exp_so3(Vec3(0, 0, M_PI / 2)) * core::exp_so3(Vec3(0.01, -0.008, 0.0));
  return core::make_transform(R, Vec3(0.002, -0.0015, 0.30));
}

Eigen::Matrix4d default_T_base_phantom(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Mat3 R = core::exp_so3(Vec3(0.03 * u(rng), 0.03 * u(rng), M_PI * u(rng)));
  return core::make_transform(R, Vec3(0.42 + 0.03 * u(rng), 0.0 + 0.03 * u(rng), -0.32));
}

double auto_exposure_for(double depth_m) {
  // Irradiance falls with 1/r^2 from the scope tip; a camera's AE keeps mid-grey near the tip.
  const double r = depth_m + 0.01;
  return 0.75 * (r / 0.06) * (r / 0.06);
}

ToolState random_tool_on(const Phantom& ph, std::mt19937_64& rng, double max_offset_m) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ToolState tool;
  const double sx = (2 * u(rng) - 1) * max_offset_m, sy = (2 * u(rng) - 1) * max_offset_m;
  Vec3 S, n;
  ph.surface_at(sx, sy, &S, &n);
  // The tool enters through its own trocar, 0.10-0.16 m away and 0.07-0.13 m above.
  const Mat3 R = ph.T_base_phantom.topLeftCorner<3, 3>();
  const double az = 2 * M_PI * u(rng);
  const Vec3 trocar = S + R * Vec3(std::cos(az) * (0.10 + 0.06 * u(rng)),
                                   std::sin(az) * (0.10 + 0.06 * u(rng)), 0.07 + 0.06 * u(rng));
  Vec3 a = (S - trocar).normalized();
  tool.geometry = ToolGeometry{};
  const double L = tool.geometry.jaw_length_m;
  const double hover = L * std::max(0.0, -a.dot(n)) + 0.001 + 0.010 * u(rng);
  tool.tip_base = S + hover * n;
  tool.axis_base = (tool.tip_base - trocar).normalized();
  tool.roll_rad = 2 * M_PI * u(rng);
  tool.jaw_angle_rad = (70.0 * M_PI / 180.0) * std::pow(u(rng), 0.8);
  return tool;
}

namespace {
// Distance from point c to the instrument's shaft segment (tip back 0.4 m).
double distance_to_shaft(const ToolState& tool, const Vec3& c) {
  const Vec3 a = tool.axis_base.normalized();
  const double s = std::clamp((c - tool.tip_base).dot(a), -0.4, 0.0);
  return (c - (tool.tip_base + s * a)).norm();
}
}  // namespace

double lens_clearance(const ToolState& tool, const Eigen::Matrix4d& T_base_cam) {
  return distance_to_shaft(tool, T_base_cam.topRightCorner<3, 1>());
}

Eigen::Matrix4d random_view_of(const ToolState& tool, const Phantom& ph, double d_min, double d_max,
                               double hfov_rad, std::mt19937_64& rng, Vec3* trocar_out) {
  // A shaft passing within 3 cm of the lens is not a view anyone holds: draw again.
  Eigen::Matrix4d T;
  for (int attempt = 0; attempt < 50; ++attempt) {
    T = random_view_once(tool, ph, d_min, d_max, hfov_rad, rng, trocar_out);
    if (lens_clearance(tool, T) > 0.03) break;
  }
  return T;
}

Eigen::Matrix4d random_view_once(const ToolState& tool, const Phantom& ph, double d_min,
                                 double d_max, double hfov_rad, std::mt19937_64& rng,
                                 Vec3* trocar_out) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Mat3 R = ph.T_base_phantom.topLeftCorner<3, 3>();
  const Vec3 up = R.col(2);
  // Tip reference: the middle of the jaws, so the metal sits inside the view.
  const Vec3 tip = tool.tip_base + 0.5 * tool.geometry.jaw_length_m * tool.axis_base;
  const double d = d_min + (d_max - d_min) * u(rng);
  // Trocar 0.17-0.25 m from the tip, elevated 45-80 degrees.
  const double az = 2 * M_PI * u(rng), el = (45.0 + 35.0 * u(rng)) * M_PI / 180.0;
  const double dist = 0.17 + 0.08 * u(rng);
  const Vec3 horiz = R * Vec3(std::cos(az), std::sin(az), 0.0);
  const Vec3 trocar = tip + dist * (std::cos(el) * horiz + std::sin(el) * up);
  // Aim the scope off the tip by up to ~60% of the half field of view.
  const double off = 0.6 * std::tan(0.5 * hfov_rad) * d * std::sqrt(u(rng));
  const double phi = 2 * M_PI * u(rng);
  const Vec3 toward = (tip - trocar).normalized();
  const Vec3 e1 = toward.unitOrthogonal(), e2 = toward.cross(e1);
  const Vec3 aim = tip + off * (std::cos(phi) * e1 + std::sin(phi) * e2);
  const Vec3 dir = (aim - trocar).normalized();
  const double insertion = (tip - trocar).dot(dir) - d;
  // Roll: camera x near the horizontal (surgeon's horizon), +-25 degrees.
  const Vec3 x_hint = core::exp_so3(dir * (25.0 * M_PI / 180.0) * (2 * u(rng) - 1)) * up.cross(dir);
  if (trocar_out) *trocar_out = trocar;
  return core::camera_through_trocar(trocar, dir, insertion, x_hint);
}

void randomize_lighting(RenderOptions& ro, double tip_depth_m, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ro.light_power = 0.6 + 0.9 * u(rng);
  ro.exposure = auto_exposure_for(tip_depth_m) * (0.55 + 0.9 * u(rng)) / ro.light_power;
  ro.light_tint =
      cv::Vec3f(static_cast<float>(0.9 + 0.2 * u(rng)), static_cast<float>(0.9 + 0.15 * u(rng)),
                static_cast<float>(0.8 + 0.25 * u(rng)));
  ro.read_noise = 0.004 + 0.012 * u(rng);
  ro.shot_noise = 0.006 + 0.02 * u(rng);
  ro.vignette = 0.3 + 0.35 * u(rng);
  ro.tissue_specular = 0.25 + 0.45 * u(rng);
  ro.blur_sigma_px = 0.4 + 0.6 * u(rng);
}

SequenceScene make_sequence_scene(TissueStyle style, const SequenceProtocol& pr, std::uint64_t seed,
                                  const PhantomOptions& tmpl) {
  std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ull + 5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SequenceScene sc;
  PhantomOptions po = tmpl;
  po.style = style;
  po.T_base_phantom = default_T_base_phantom(rng);
  po.body_height_m = 0.02 + 0.02 * u(rng);
  sc.phantom = make_phantom(po, rng());
  sc.tool = random_tool_on(sc.phantom, rng);

  // Nominal tip depth for the sequence, spread over the protocol range.
  const double d0 = pr.depth_min_m + (pr.depth_max_m - pr.depth_min_m) * u(rng);
  sc.nominal_depth_m = d0;
  const Vec3 tip = sc.tool.tip_base + 0.5 * sc.tool.geometry.jaw_length_m * sc.tool.axis_base;
  const Mat3 R = sc.phantom.T_base_phantom.topLeftCorner<3, 3>();
  const Vec3 up = R.col(2);
  double dist = 0.2;
  Vec3 dir0;
  for (int attempt = 0; attempt < 50; ++attempt) {
    const double az = 2 * M_PI * u(rng), el = (50.0 + 30.0 * u(rng)) * M_PI / 180.0;
    dist = 0.18 + 0.06 * u(rng);
    sc.trocar_base =
        tip + dist * (std::cos(el) * (R * Vec3(std::cos(az), std::sin(az), 0)) + std::sin(el) * up);
    dir0 = (tip - sc.trocar_base).normalized();
    const Mat4 T0 = core::camera_through_trocar(sc.trocar_base, dir0, dist - d0, Vec3::UnitX());
    if (lens_clearance(sc.tool, T0) > 0.035) break;  // keep the shaft clear of the lens
  }
  const double L0 = dist - d0;
  const Vec3 x_hint =
      core::exp_so3(dir0 * (20.0 * M_PI / 180.0) * (2 * u(rng) - 1)) * up.cross(dir0);

  // Amplitudes keep the tool inside ~60% of the half field of view and the depth in range.
  core::PivotPathOptions po_path;
  po_path.frames = pr.frames;
  po_path.step_m = pr.step_m;
  po_path.pivot_amplitude = 0.35 * std::tan(35.0 * M_PI / 180.0) * d0 / dist;
  po_path.insertion_amplitude_m = std::min(0.3 * d0, std::min(d0 - 0.044, 0.159 - d0));
  sc.T_base_cam = core::pivot_path(sc.trocar_base, dir0, L0, x_hint, po_path, rng);
  // Logged robot poses, optionally noisy (the sequence files carry T_base_ee).
  const Mat4 T_cam_ee = core::inverse(pr.T_ee_cam);
  std::normal_distribution<double> n(0.0, 1.0);
  for (const Mat4& T : sc.T_base_cam) {
    Mat4 T_ee = T * T_cam_ee;
    if (pr.pose_noise_m > 0 || pr.pose_noise_rad > 0) {
      core::Vec6 xi;
      for (int k = 0; k < 3; ++k) xi(k) = pr.pose_noise_m * n(rng);
      for (int k = 3; k < 6; ++k) xi(k) = pr.pose_noise_rad * n(rng);
      T_ee = T_ee * core::exp_se3(xi);
    }
    sc.T_base_ee_logged.push_back(T_ee);
  }
  sc.light_power = 0.8 + 0.4 * u(rng);
  sc.exposure = auto_exposure_for(d0) * (0.85 + 0.3 * u(rng)) / sc.light_power;
  return sc;
}

}  // namespace lapfov::sim
