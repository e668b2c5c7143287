#pragma once
// Scenes and camera motions for the data sets (SPEC §5):
//  - the paper's RoboDepth protocol: per sequence a new phantom and tool placement, the tool
//    still, the scope pivoting through its trocar and moving in ~1 mm steps for ~120 frames;
//  - single random views for the segmentation sets (varied lighting, jaw angles, poses).
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "lapfov/sim/renderer.hpp"
#include "lapfov/sim/scene.hpp"

namespace lapfov::sim {

/// Default hand-eye transform: the camera sits at the tip of a 0.30 m scope on the flange's z
/// axis, rotated 90 degrees about it, with a small mounting misalignment.
Eigen::Matrix4d default_T_ee_cam();

/// Pose of the phantom frame in `base` for a seed (in front of a UR5, below its base).
Eigen::Matrix4d default_T_base_phantom(std::mt19937_64& rng);

struct SequenceProtocol {
  int frames = 120;
  double step_m = 0.001;       ///< camera centre displacement per frame [m]
  double depth_min_m = 0.045;  ///< range of the per-sequence nominal tip depth [m]
  double depth_max_m = 0.155;
  double pose_noise_m = 0.0;    ///< std of noise added to the *logged* T_base_ee translation [m]
  double pose_noise_rad = 0.0;  ///< std of noise added to the logged rotation [rad]
  Eigen::Matrix4d T_ee_cam = default_T_ee_cam();
};

/// Everything needed to render and log one protocol sequence.
struct SequenceScene {
  Phantom phantom;
  ToolState tool;
  Eigen::Vector3d trocar_base = Eigen::Vector3d::Zero();  ///< the scope's trocar [m]
  std::vector<Eigen::Matrix4d> T_base_cam;                ///< true camera poses
  std::vector<Eigen::Matrix4d> T_base_ee_logged;          ///< logged poses (with optional noise)
  double nominal_depth_m = 0.0;
  double exposure = 1.0;
  double light_power = 1.0;
};

/// Builds a sequence scene: phantom of `style`, tool placement, trocar and camera path.
SequenceScene make_sequence_scene(TissueStyle style, const SequenceProtocol& protocol,
                                  std::uint64_t seed, const PhantomOptions& phantom_template = {});

/// A random tool placement on the phantom (tip hovering near/over tissue) for a seed.
ToolState random_tool_on(const Phantom& phantom, std::mt19937_64& rng, double max_offset_m = 0.03);

/// A random laparoscope view of `tool` through a random trocar: tip depth in [d_min, d_max],
/// tip somewhere in the central part of the image, random roll about the scope axis.
Eigen::Matrix4d random_view_of(const ToolState& tool, const Phantom& phantom, double d_min,
                               double d_max, double hfov_rad, std::mt19937_64& rng,
                               Eigen::Vector3d* trocar_out = nullptr);

/// One draw of random_view_of without the lens-clearance check.
Eigen::Matrix4d random_view_once(const ToolState& tool, const Phantom& phantom, double d_min,
                                 double d_max, double hfov_rad, std::mt19937_64& rng,
                                 Eigen::Vector3d* trocar_out = nullptr);

/// Distance from the camera centre to the instrument's shaft [m].
double lens_clearance(const ToolState& tool, const Eigen::Matrix4d& T_base_cam);

/// Varied lighting for the segmentation sets (light power, tint, exposure, noise).
void randomize_lighting(RenderOptions& ro, double tip_depth_m, std::mt19937_64& rng);

/// Exposure that renders tissue at `depth_m` at a pleasant brightness (a camera's auto-exposure).
double auto_exposure_for(double depth_m);

}  // namespace lapfov::sim
