#include "lapfov/core/rcm.hpp"

#include <cmath>

namespace lapfov::core {

std::vector<Mat4> pivot_path(const Vec3& p_base_trocar, const Vec3& view_dir0_base,
                             double insertion0_m, const Vec3& x_hint_base,
                             const PivotPathOptions& opt, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vec3& dir0 = view_dir0_base;
  const Vec3 e1 = dir0.unitOrthogonal(), e2 = dir0.cross(e1);
  // Each of (pivot 1, pivot 2, insertion) is a normalised sum of three sinusoids.
  double f[3][3], ph[3][3], a[3][3];
  for (int k = 0; k < 3; ++k)
    for (int h = 0; h < 3; ++h) {
      f[k][h] = (h + 1) * (0.6 + 0.8 * u(rng));
      ph[k][h] = 2 * M_PI * u(rng);
      a[k][h] = std::pow(0.5, h) * (0.5 + 0.5 * u(rng));
    }
  auto coord = [&](int k, double s) {
    double sum = 0, norm = 0;
    for (int h = 0; h < 3; ++h) sum += a[k][h] * std::sin(f[k][h] * s + ph[k][h]), norm += a[k][h];
    return sum / norm;
  };
  double v0[3] = {0.0, 0.0, 0.0};
  if (opt.anchored)
    for (int k = 0; k < 3; ++k) v0[k] = coord(k, 0.0);
  auto at = [&](double s, Vec3& dir, double& L) {
    double v[3];
    for (int k = 0; k < 3; ++k) v[k] = coord(k, s) - v0[k];
    dir = (dir0 + opt.pivot_amplitude * (v[0] * e1 + v[1] * e2)).normalized();
    L = insertion0_m + opt.insertion_amplitude_m * v[2];
  };
  // Walk the path at fine resolution; emit a pose each time the camera centre is one step
  // (straight-line distance) from the last emitted one.
  std::vector<Mat4> poses;
  Vec3 dir;
  double L = 0;
  at(0.0, dir, L);
  Vec3 last = p_base_trocar + L * dir;
  poses.push_back(camera_through_trocar(p_base_trocar, dir, L, x_hint_base));
  const double ds = 1e-4;
  for (double s = 0.0; static_cast<int>(poses.size()) < opt.frames && s < 1e4;) {
    s += ds;
    at(s, dir, L);
    const Vec3 c = p_base_trocar + L * dir;
    if ((c - last).norm() >= opt.step_m) {
      last = c;
      poses.push_back(camera_through_trocar(p_base_trocar, dir, L, x_hint_base));
    }
  }
  return poses;
}

}  // namespace lapfov::core
