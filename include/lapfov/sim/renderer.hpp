#pragma once
// Laparoscope image formation for the phantom scene: z-buffered rasterisation of the tissue mesh
// (perspective-correct, so depth is exact for the mesh), exact ray casting of the instrument,
// coaxial point light at the scope tip with inverse-square falloff, diffuse + wet specular
// shading, vignetting and a circular field stop, optics blur and sensor noise.
//
//   lapfov::sim::Renderer r(lapfov::sim::RenderOptions{});   // buffers sized once
//   lapfov::sim::RenderOutput out;
//   r.render(phantom, &tool, T_base_cam, /*noise_seed=*/42, out);
//   // out.image CV_8UC3 RGB, out.depth CV_32F [m] (0 = nothing hit), out.tip_mask / tool_mask
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lapfov/core/camera.hpp"
#include "lapfov/sim/scene.hpp"

namespace lapfov::sim {

struct RenderOptions {
  core::PinholeCamera camera = core::PinholeCamera::from_hfov(320, 256, 70.0 * M_PI / 180.0);
  double light_power = 1.0;            ///< irradiance scale at `light_ref_distance_m`
  double light_ref_distance_m = 0.06;  ///< distance at which a white diffuser facing the scope is 1
  double exposure = 1.0;               ///< linear gain before tone mapping
  cv::Vec3f light_tint{1.f, 0.97f, 0.92f};  ///< white balance of the light (linear RGB)
  double ambient = 0.02;                    ///< fraction of unlit ambient (inter-reflections)
  double vignette = 0.45;                   ///< brightness lost at the field-stop edge (radial r^2)
  double field_stop_radius =
      0.52;                    ///< circular field stop radius, fraction of image width; 0 = none
  double blur_sigma_px = 0.6;  ///< optics blur [px]; 0 = none
  double read_noise = 0.008;   ///< additive Gaussian noise std (in [0,1] units)
  double shot_noise = 0.012;   ///< signal-dependent noise: std = shot_noise * sqrt(value)
  bool noise = true;
  double tissue_shininess = 90.0;
  double tissue_specular = 0.7;
};

struct RenderOutput {
  cv::Mat image;         ///< CV_8UC3 RGB
  cv::Mat depth;         ///< CV_32FC1 z-depth in the cam frame [m], 0 where nothing is hit
  cv::Mat tip_mask;      ///< CV_8UC1 0/255: metal tip (clevis + jaws)
  cv::Mat tool_mask;     ///< CV_8UC1 0/255: whole instrument (shaft + tip)
  cv::Mat surface_base;  ///< CV_32FC3 hit point in base [m] (only when requested)
};

enum class Material : std::uint8_t { kNone = 0, kTissue = 1, kShaft = 2, kClevis = 3, kJaw = 4 };

/// Ray/instrument intersection in any frame: ray o + t*d (t > t_min). Returns the nearest t or
/// +inf, with the material and the surface normal. Exposed for tests and for the cylinder
/// baseline's ground truth.
double intersect_tool(const ToolState& tool, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      Material* material, Eigen::Vector3d* normal, double t_min = 1e-6);

/// Expresses the tool in another frame (e.g. the camera): T_new_old applied to its points.
ToolState transform_tool(const ToolState& tool, const Eigen::Matrix4d& T_new_old);

class Renderer {
 public:
  explicit Renderer(const RenderOptions& options);
  const RenderOptions& options() const { return options_; }
  RenderOptions& mutable_options() { return options_; }

  /// Renders one frame. `tool` may be null (tissue only). Deterministic for `noise_seed`.
  void render(const Phantom& phantom, const ToolState* tool, const Eigen::Matrix4d& T_base_cam,
              std::uint64_t noise_seed, RenderOutput& out, bool want_surface = false);

 private:
  void rasterize(const Phantom& phantom);
  void cast_tool(const ToolState& tool_cam);
  void shade(const Phantom& phantom, const ToolState* tool_cam, cv::Mat& linear);

  RenderOptions options_;
  // Per-frame buffers, sized once.
  cv::Mat zbuf_;    ///< CV_32F
  cv::Mat tri_;     ///< CV_32S triangle id (tissue)
  cv::Mat bary_;    ///< CV_32FC2 perspective-correct barycentrics (b1, b2)
  cv::Mat mat_;     ///< CV_8U Material
  cv::Mat normal_;  ///< CV_32FC3 tool normal (cam frame)
  cv::Mat linear_;  ///< CV_32FC3 linear radiance
  cv::Mat noise_;   ///< CV_32FC3 sensor noise draw
  std::vector<float> tone_lut_;
  std::vector<Eigen::Vector3f> v_cam_;
  std::vector<Eigen::Vector3f> n_cam_;
  std::vector<Eigen::Vector2f> v_px_;
};

}  // namespace lapfov::sim
