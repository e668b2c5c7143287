#include "lapfov/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "lapfov/core/se3.hpp"
#include "noise.hpp"

namespace lapfov::sim {

namespace {

using detail::fbm;

struct Palette {
  cv::Vec3f base, body, fat, vessel, dark;
};

// Linear-RGB albedos. Set 1 (uterus phantom): pink-red silicone with a paler dome, yellow fat
// patches and dark-red vessels. Set 2 (another trainer): liver-like red-brown lobes, paler
// gallbladder-like patch, orange-yellow fat, purple vessels.
Palette palette_for(TissueStyle style, std::mt19937_64& rng) {
  std::uniform_real_distribution<float> j(-0.04f, 0.04f);
  auto jit = [&](cv::Vec3f c) {
    for (int k = 0; k < 3; ++k) c[k] = std::clamp(c[k] * (1.f + 3.f * j(rng)), 0.f, 1.f);
    return c;
  };
  if (style == TissueStyle::kUterusPhantom)
    return {jit({0.62f, 0.16f, 0.14f}), jit({0.78f, 0.40f, 0.36f}), jit({0.85f, 0.70f, 0.30f}),
            jit({0.36f, 0.03f, 0.05f}), jit({0.30f, 0.05f, 0.05f})};
  return {jit({0.36f, 0.09f, 0.06f}), jit({0.55f, 0.42f, 0.22f}), jit({0.90f, 0.62f, 0.18f}),
          jit({0.28f, 0.06f, 0.22f}), jit({0.18f, 0.04f, 0.04f})};
}

cv::Mat lerp3(const cv::Mat& a, const cv::Mat& b, const cv::Mat& t) {
  cv::Mat out(a.size(), CV_32FC3);
  out.forEach<cv::Vec3f>([&](cv::Vec3f& o, const int* p) {
    const float s = std::clamp(t.at<float>(p[0], p[1]), 0.f, 1.f);
    o = a.at<cv::Vec3f>(p[0], p[1]) * (1.f - s) + b.at<cv::Vec3f>(p[0], p[1]) * s;
  });
  return out;
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

namespace {

// The height field (phantom z, metres): undulation, folds, lobes, the rim.
void make_heights(const PhantomOptions& opt, std::mt19937_64& rng, Phantom& ph) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int G = opt.grid;
  const double E = opt.extent_m;
  ph.heights.assign(static_cast<size_t>(G) * G, 0.f);
  if (!opt.flat) {
    cv::Mat undul = fbm(G, 4, 3, 0.5, rng);  // broad undulation of the base, +-4 mm
    cv::Mat folds = detail::ridged(G, 3, 2, rng);
    struct Lobe {
      double cx, cy, a, b, h, rot;
    };
    std::vector<Lobe> lobes;
    if (opt.style == TissueStyle::kUterusPhantom) {
      lobes.push_back({(u(rng) - 0.5) * 0.03, (u(rng) - 0.5) * 0.03, 0.045 + 0.02 * u(rng),
                       0.035 + 0.015 * u(rng), opt.body_height_m * (0.7 + 0.5 * u(rng)),
                       u(rng) * M_PI});
    } else {
      const int n = 2 + static_cast<int>(u(rng) * 2);
      for (int i = 0; i < n; ++i)
        lobes.push_back({(u(rng) - 0.5) * 0.10, (u(rng) - 0.5) * 0.10, 0.05 + 0.04 * u(rng),
                         0.03 + 0.02 * u(rng), opt.body_height_m * (0.4 + 0.5 * u(rng)),
                         u(rng) * M_PI});
    }
    for (int iy = 0; iy < G; ++iy)
      for (int ix = 0; ix < G; ++ix) {
        const double x = (ix / double(G - 1) - 0.5) * E, y = (iy / double(G - 1) - 0.5) * E;
        double h = 0.008 * (undul.at<float>(iy, ix) - 0.5) + 0.003 * folds.at<float>(iy, ix);
        for (const auto& L : lobes) {
          const double c = std::cos(L.rot), s = std::sin(L.rot);
          const double xr = c * (x - L.cx) + s * (y - L.cy), yr = -s * (x - L.cx) + c * (y - L.cy);
          const double r2 = (xr * xr) / (L.a * L.a) + (yr * yr) / (L.b * L.b);
          if (r2 < 1.0) h = std::max(h, h + L.h * std::pow(1.0 - r2, 1.5));
        }
        // Raised rim towards the border: the trainer's walls fill the far field.
        const double r = std::max(std::abs(x), std::abs(y)) / (0.5 * E);
        h += 0.05 * smoothstep(0.75, 1.0, r);
        ph.heights[static_cast<size_t>(iy) * G + ix] = static_cast<float>(h);
      }
  }
}

// The mesh in base: vertices, normals, uv and triangles of the height field.
void make_mesh(const PhantomOptions& opt, Phantom& ph) {
  const int G = opt.grid;
  const double E = opt.extent_m;
  const Eigen::Matrix3d R = opt.T_base_phantom.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = opt.T_base_phantom.topRightCorner<3, 1>();
  ph.vertices_base.resize(static_cast<size_t>(G) * G);
  ph.normals_base.resize(ph.vertices_base.size());
  ph.uv.resize(ph.vertices_base.size());
  const double dx = E / (G - 1);
  auto H = [&](int ix, int iy) {
    ix = std::clamp(ix, 0, G - 1), iy = std::clamp(iy, 0, G - 1);
    return static_cast<double>(ph.heights[static_cast<size_t>(iy) * G + ix]);
  };
  for (int iy = 0; iy < G; ++iy)
    for (int ix = 0; ix < G; ++ix) {
      const size_t k = static_cast<size_t>(iy) * G + ix;
      const Eigen::Vector3d p((ix / double(G - 1) - 0.5) * E, (iy / double(G - 1) - 0.5) * E,
                              H(ix, iy));
      ph.vertices_base[k] = (R * p + t).cast<float>();
      const Eigen::Vector3d n(-(H(ix + 1, iy) - H(ix - 1, iy)) / (2 * dx),
                              -(H(ix, iy + 1) - H(ix, iy - 1)) / (2 * dx), 1.0);
      ph.normals_base[k] = (R * n.normalized()).cast<float>();
      ph.uv[k] =
          Eigen::Vector2f(static_cast<float>(ix) / (G - 1), static_cast<float>(iy) / (G - 1));
    }
  ph.triangles.reserve(static_cast<size_t>(G - 1) * (G - 1) * 2);
  for (int iy = 0; iy + 1 < G; ++iy)
    for (int ix = 0; ix + 1 < G; ++ix) {
      const int a = iy * G + ix, b = a + 1, c = a + G, d = c + 1;
      ph.triangles.emplace_back(a, b, d);
      ph.triangles.emplace_back(a, d, c);
    }
}

// The textures, in uv space so they stick to the surface in every view: albedo, specular, bump.
void make_textures(const PhantomOptions& opt, std::mt19937_64& rng, Phantom& ph) {
  const int G = opt.grid;
  const int T = opt.texture_px;
  const Palette pal = palette_for(opt.style, rng);
  const double tex_scale = opt.style == TissueStyle::kUterusPhantom ? 1.0 : 1.7;
  cv::Mat base(T, T, CV_32FC3, cv::Scalar(pal.base[0], pal.base[1], pal.base[2]));
  cv::Mat body(T, T, CV_32FC3, cv::Scalar(pal.body[0], pal.body[1], pal.body[2]));
  cv::Mat fat(T, T, CV_32FC3, cv::Scalar(pal.fat[0], pal.fat[1], pal.fat[2]));
  cv::Mat vessel(T, T, CV_32FC3, cv::Scalar(pal.vessel[0], pal.vessel[1], pal.vessel[2]));

  // Blend base -> body with height (the dome is paler), plus mottling.
  cv::Mat hmap(G, G, CV_32F, ph.heights.data());
  cv::Mat hup;
  cv::resize(hmap, hup, cv::Size(T, T), 0, 0, cv::INTER_LINEAR);
  cv::Mat body_w = hup * (1.0 / std::max(1e-3, opt.body_height_m));
  cv::Mat mottle = fbm(T, static_cast<int>(12 * tex_scale), 5, 0.55, rng);
  body_w = body_w * 0.8 + (mottle - 0.5) * 0.6;
  cv::Mat alb = lerp3(base, body, body_w);

  // Fat: thresholded low-frequency noise.
  cv::Mat fatn = fbm(T, static_cast<int>(6 * tex_scale), 4, 0.5, rng);
  cv::Mat fat_w;
  const double fat_level = opt.style == TissueStyle::kUterusPhantom ? 0.62 : 0.56;
  fat_w = (fatn - fat_level) * 8.0;
  alb = lerp3(alb, fat, fat_w);

  // Vessels: large branching walks + fine capillary ridges.
  cv::Mat ves = cv::Mat::zeros(T, T, CV_32F);
  detail::draw_vessels(ves, opt.style == TissueStyle::kUterusPhantom ? 28 : 18,
                       T / 400.0 * (opt.style == TissueStyle::kUterusPhantom ? 1.0 : 1.6), rng);
  cv::GaussianBlur(ves, ves, cv::Size(0, 0), 1.2);
  cv::Mat cap = detail::ridged(T, static_cast<int>(20 * tex_scale), 3, rng);
  cv::Mat cap_w;
  cv::threshold(cap, cap_w, 0.93, 1.0, cv::THRESH_TOZERO);
  cap_w = (cap_w - 0.93) * 10.0;
  cv::Mat ves_w;
  cv::max(cv::Mat(ves * 0.9), cv::Mat(cap_w * 0.5), ves_w);
  alb = lerp3(alb, vessel, ves_w);

  // Fine speckle/grain.
  cv::Mat grain = fbm(T, static_cast<int>(160 * tex_scale), 2, 0.5, rng);
  alb.forEach<cv::Vec3f>(
      [&](cv::Vec3f& a, const int* p) { a *= 0.85f + 0.3f * grain.at<float>(p[0], p[1]); });
  ph.albedo = alb;

  // Wetness/specular strength: mostly wet, drier patches.
  cv::Mat wet = fbm(T, 8, 4, 0.5, rng);
  ph.specular = 0.35 + wet * 0.9;
  ph.specular.setTo(0.2, fat_w > 0.5);  // fat is less glossy

  // Bump: gradients of a fine height noise (tissue micro-relief) and the vessels (raised).
  cv::Mat micro = fbm(T, static_cast<int>(60 * tex_scale), 3, 0.5, rng) + ves * 0.6;
  cv::Mat gx, gy;
  cv::Sobel(micro, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(micro, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  const float bump_gain = 6.0f;
  std::vector<cv::Mat> ch{gx * bump_gain, gy * bump_gain};
  cv::merge(ch, ph.bump);
}

}  // namespace

Phantom make_phantom(const PhantomOptions& opt, std::uint64_t seed) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 17);
  Phantom ph;
  ph.options = opt;
  ph.grid = opt.grid;
  ph.T_base_phantom = opt.T_base_phantom;
  make_heights(opt, rng, ph);
  make_mesh(opt, ph);
  make_textures(opt, rng, ph);
  return ph;
}

double Phantom::height_at(double x_m, double y_m) const {
  const double E = options.extent_m;
  const double fx = std::clamp((x_m / E + 0.5) * (grid - 1), 0.0, grid - 1.0 - 1e-9);
  const double fy = std::clamp((y_m / E + 0.5) * (grid - 1), 0.0, grid - 1.0 - 1e-9);
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const double ax = fx - ix, ay = fy - iy;
  auto h = [&](int i, int j) { return heights[static_cast<size_t>(j) * grid + i]; };
  return (1 - ax) * (1 - ay) * h(ix, iy) + ax * (1 - ay) * h(ix + 1, iy) +
         (1 - ax) * ay * h(ix, iy + 1) + ax * ay * h(ix + 1, iy + 1);
}

void Phantom::surface_at(double x_m, double y_m, Eigen::Vector3d* p_base,
                         Eigen::Vector3d* n_base) const {
  const double e = 0.001;
  const double h = height_at(x_m, y_m);
  const Eigen::Matrix3d R = T_base_phantom.topLeftCorner<3, 3>();
  if (p_base) *p_base = R * Eigen::Vector3d(x_m, y_m, h) + T_base_phantom.topRightCorner<3, 1>();
  if (n_base) {
    const Eigen::Vector3d n(-(height_at(x_m + e, y_m) - height_at(x_m - e, y_m)) / (2 * e),
                            -(height_at(x_m, y_m + e) - height_at(x_m, y_m - e)) / (2 * e), 1.0);
    *n_base = R * n.normalized();
  }
}

}  // namespace lapfov::sim
