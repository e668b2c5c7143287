// inspect_sequence: validates a lapfov.sequence/1 file and prints what it holds (sequences,
// frames, image size, fields, pose path length, step statistics, GT depth range).
#include <cmath>
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "lapfov/app/cli.hpp"
#include "lapfov/data/sequence.hpp"

using namespace lapfov;

int main(int argc, char** argv) {
  CLI::App app{"inspect_sequence: validate an HDF5 sequence file and summarise it",
               "inspect_sequence"};
  lapfov::app::add_config_option(app);
  std::string path;
  bool json = false, read_frames = false;
  app.add_option("file", path, "sequence file (lapfov.sequence/1)")->required();
  app.add_flag("--json", json, "print the summary as JSON");
  app.add_flag("--read-frames", read_frames, "also decode every frame (finds truncated chunks)");
  lapfov::app::mark_paths(app, lapfov::app::PathRole::kRead, {"file"});
  return lapfov::app::run_main(app, argc, argv, [&] {
    data::SequenceFile f(path);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& name : f.names()) {
      const auto& m = f.meta(name);
      const auto& P = f.poses(name);
      double path_m = 0, step_min = 1e9, step_max = 0;
      for (size_t i = 1; i < P.size(); ++i) {
        const Eigen::Matrix4d Tc0 = P[i - 1] * m.T_ee_cam, Tc1 = P[i] * m.T_ee_cam;
        const double s = (Tc1.topRightCorner<3, 1>() - Tc0.topRightCorner<3, 1>()).norm();
        path_m += s;
        step_min = std::min(step_min, s);
        step_max = std::max(step_max, s);
      }
      if (read_frames)
        for (int i = 0; i < m.num_frames; ++i) f.read_frame(name, i);
      out.push_back({{"name", name},
                     {"frames", m.num_frames},
                     {"width", m.width},
                     {"height", m.height},
                     {"fx", m.K(0, 0)},
                     {"depth", m.has_depth},
                     {"tip_mask", m.has_tip_mask},
                     {"tool_mask", m.has_tool_mask},
                     {"camera_path_m", path_m},
                     {"step_min_m", P.size() > 1 ? step_min : 0.0},
                     {"step_max_m", step_max}});
      if (!json)
        std::printf(
            "%-10s %4d frames %dx%d fx=%.1f  depth:%s tip:%s tool:%s  camera path %.1f mm, step "
            "%.2f-%.2f mm\n",
            name.c_str(), m.num_frames, m.width, m.height, m.K(0, 0), m.has_depth ? "y" : "n",
            m.has_tip_mask ? "y" : "n", m.has_tool_mask ? "y" : "n", path_m * 1e3,
            (P.size() > 1 ? step_min : 0.0) * 1e3, step_max * 1e3);
    }
    if (json) std::cout << out.dump(2) << "\n";
    return 0;
  });
}
