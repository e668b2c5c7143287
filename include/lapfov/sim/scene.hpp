#pragma once
// The synthetic laparoscopic scene (SPEC §5): a textured tissue body on a base (a triangle mesh
// over a height field, so rendered depth is exact for the mesh) and a 5 mm instrument (analytic
// shaft cylinder, clevis and two jaws, ray-cast exactly). Everything is expressed in `base`.
//
//   lapfov::sim::PhantomOptions po;            // style, size, resolution
//   auto phantom = lapfov::sim::make_phantom(po, /*seed=*/3);
//   lapfov::sim::ToolState tool = lapfov::sim::place_tool_on(phantom, ...);
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace lapfov::sim {

/// Background families: Set 1 is the uterus phantom on its trainer base; Set 2 another trainer
/// (a liver/gallbladder-like pad with different colours, texture scale and base).
enum class TissueStyle { kUterusPhantom = 1, kTrainerPad = 2 };

struct PhantomOptions {
  TissueStyle style = TissueStyle::kUterusPhantom;
  double extent_m = 0.40;  ///< side of the square tissue patch [m]
  int grid = 201;          ///< mesh vertices per side (2 mm spacing at 0.40 m)
  int texture_px = 1536;   ///< albedo texture resolution per side
  /// Pose of the phantom's local frame (x, y on the table, z up) in `base` [m].
  Eigen::Matrix4d T_base_phantom = Eigen::Matrix4d::Identity();
  double body_height_m = 0.03;  ///< height of the central body above the base [m]
  bool flat = false;            ///< a flat plane (for ground-truth tests)
};

/// Tissue mesh + surface textures. Immutable once built.
struct Phantom {
  PhantomOptions options;
  int grid = 0;
  std::vector<Eigen::Vector3f> vertices_base;  ///< grid*grid vertex positions in base [m]
  std::vector<Eigen::Vector3f> normals_base;   ///< per-vertex normals in base
  std::vector<Eigen::Vector2f> uv;             ///< per-vertex texture coordinates in [0,1]^2
  std::vector<Eigen::Vector3i> triangles;      ///< vertex indices
  cv::Mat albedo;                              ///< CV_32FC3 linear RGB albedo, texture_px^2
  cv::Mat specular;                            ///< CV_32FC1 wetness/specular strength
  cv::Mat bump;  ///< CV_32FC2 normal perturbation (du, dv) in tangent space
  Eigen::Matrix4d T_base_phantom = Eigen::Matrix4d::Identity();

  /// Surface height (phantom z) at phantom-local (x, y), bilinear over the mesh grid (the mesh's
  /// own piecewise-planar surface is the ground truth; this is only for placing things on it).
  double height_at(double x_m, double y_m) const;
  /// Surface point and normal in base at phantom-local (x, y).
  void surface_at(double x_m, double y_m, Eigen::Vector3d* p_base, Eigen::Vector3d* n_base) const;
  std::vector<float> heights;  ///< grid*grid heights (phantom z) [m]
};

/// Builds a phantom deterministically from `seed`.
Phantom make_phantom(const PhantomOptions& options, std::uint64_t seed);

/// A 5 mm laparoscopic grasper. Shaft radius 2.5 mm (SPEC §5), metal clevis and two jaws.
struct ToolGeometry {
  double shaft_radius_m = 0.0025;
  double clevis_length_m = 0.006;  ///< metal part between shaft end and jaw pivot [m]
  double jaw_length_m = 0.014;
  double jaw_width_m = 0.0036;      ///< across, at the root [m]
  double jaw_thickness_m = 0.0016;  ///< each jaw [m]
};

struct ToolState {
  Eigen::Vector3d tip_base = Eigen::Vector3d::Zero();    ///< jaw pivot point ("tip" reference)
  Eigen::Vector3d axis_base = Eigen::Vector3d::UnitZ();  ///< unit shaft direction, towards the tip
  double roll_rad = 0.0;       ///< rotation of the jaw plane about the shaft axis
  double jaw_angle_rad = 0.3;  ///< full opening angle between the jaws
  ToolGeometry geometry;
  bool visible = true;
};

}  // namespace lapfov::sim
