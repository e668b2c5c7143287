#pragma once
// An ensemble of exported RoboDepth models as one TorchScript file (beyond the paper). The
// members' metric depths are averaged in log space (a geometric mean, so an over- and an
// under-estimate by the same factor cancel), optionally over each member's mirrored view too
// (test-time flip: the image is mirrored left-right, the depth predicted, and mirrored back).
// The file has the members' input contract (raw RGB [B,3,H,W] in [0,1] -> depth [B,1,H,W] in m),
// so DepthPredictor, eval_depth and deploy load it like any single model. No LibTorch here.
//
//   lapfov::perception::DepthEnsembleOptions o;
//   o.flip = true;
//   lapfov::perception::export_depth_ensemble({"runs/a/robodepth.pt", "runs/b/robodepth.pt"},
//                                             o, "weights/robodepth_phantom.pt");
#include <string>
#include <vector>

namespace lapfov::perception {

struct DepthEnsembleOptions {
  bool flip = false;              ///< also average each member over the mirrored image
  std::string extra_json = "{}";  ///< merged into the card's top level (e.g. provenance, metrics)
};

/// Loads each member after verifying its card, checks that all are depth models with the same
/// input size and depth range, and writes the ensemble to `out_path` with its card: kind "depth",
/// architecture "robodepth_ensemble", the members' input size and Dmin/Dmax, and `members` (file,
/// sha256 and training section of each). Throws std::invalid_argument for an empty list or members
/// that do not agree, std::runtime_error for unreadable members or an unwritable output.
void export_depth_ensemble(const std::vector<std::string>& member_paths,
                           const DepthEnsembleOptions& options, const std::string& out_path);

/// The TorchScript source of the ensemble's forward for `members` members (exposed for tests).
std::string depth_ensemble_forward_source(int members, bool flip);

}  // namespace lapfov::perception
