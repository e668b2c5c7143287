#include "lapfov/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "lapfov/core/se3.hpp"

namespace lapfov::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kNear = 0.003f;  // near plane [m]; the scope never gets this close to tissue
constexpr double kShaftLength = 0.45;

// Finite cylinder (axis through c along unit a, s in [s0, s1], radius r), lateral surface only.
double ray_cylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                    const Eigen::Vector3d& a, double r, double s0, double s1, double t_min,
                    Eigen::Vector3d* n) {
  const Eigen::Vector3d oc = o - c;
  const Eigen::Vector3d dp = d - d.dot(a) * a;
  const Eigen::Vector3d op = oc - oc.dot(a) * a;
  const double A = dp.squaredNorm(), B = 2 * dp.dot(op), C = op.squaredNorm() - r * r;
  if (A < 1e-18) return kInf;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return kInf;
  const double sq = std::sqrt(disc);
  for (double t : {(-B - sq) / (2 * A), (-B + sq) / (2 * A)}) {
    if (t <= t_min) continue;
    const double s = (oc + t * d).dot(a);
    if (s < s0 || s > s1) continue;
    if (n) *n = (op + t * dp).normalized();
    return t;
  }
  return kInf;
}

// Disc of radius r (and inner radius r_in) centred at c with normal a.
double ray_disc(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                const Eigen::Vector3d& a, double r_in, double r, double t_min) {
  const double den = d.dot(a);
  if (std::abs(den) < 1e-12) return kInf;
  const double t = (c - o).dot(a) / den;
  if (t <= t_min) return kInf;
  const double rr = (o + t * d - c).squaredNorm();
  return (rr <= r * r && rr >= r_in * r_in) ? t : kInf;
}

// Oriented box with corner frame (origin c, orthonormal axes ex, ey, ez), extent
// [0,lx]x[y0,y1]x[z0,z1].
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
               const Eigen::Matrix3d& axes, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
               double t_min, Eigen::Vector3d* n) {
  const Eigen::Vector3d ol = axes.transpose() * (o - c), dl = axes.transpose() * d;
  double t0 = -kInf, t1 = kInf;
  int axis0 = -1;
  double sign0 = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dl[k]) < 1e-15) {
      if (ol[k] < lo[k] || ol[k] > hi[k]) return kInf;
      continue;
    }
    double ta = (lo[k] - ol[k]) / dl[k], tb = (hi[k] - ol[k]) / dl[k];
    double s = -1;
    if (ta > tb) std::swap(ta, tb), s = 1;
    if (ta > t0) t0 = ta, axis0 = k, sign0 = s;
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  if (t0 <= t_min || axis0 < 0) return kInf;
  if (n) *n = sign0 * axes.col(axis0);
  return t0;
}

struct JawFrame {
  Eigen::Matrix3d axes;  // columns: along jaw, hinge axis, opening normal
};

void jaw_frames(const ToolState& tool, JawFrame* j1, JawFrame* j2) {
  const Eigen::Vector3d a = tool.axis_base.normalized();
  const Eigen::Vector3d ref =
      std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  Eigen::Vector3d h0 = a.cross(ref).normalized();
  const Eigen::Vector3d o0 = a.cross(h0);
  const double cr = std::cos(tool.roll_rad), sr = std::sin(tool.roll_rad);
  const Eigen::Vector3d h = cr * h0 + sr * o0;  // hinge axis
  const Eigen::Vector3d op = a.cross(h);        // opening direction
  const double half = 0.5 * tool.jaw_angle_rad;
  for (int k = 0; k < 2; ++k) {
    const double sgn = k == 0 ? 1.0 : -1.0;
    const Eigen::Vector3d dir = std::cos(half) * a + sgn * std::sin(half) * op;
    // Outward normal of the jaw's inner face plane: closed jaws meet on the shaft axis.
    const Eigen::Vector3d nrm = sgn * std::cos(half) * op - std::sin(half) * a;
    JawFrame& f = k == 0 ? *j1 : *j2;
    f.axes.col(0) = dir;
    f.axes.col(1) = h;
    f.axes.col(2) = nrm;
  }
}

float srgb_encode(float x) {
  // Gamma 2.2 with a soft shoulder so highlights saturate like a real sensor.
  x = std::max(0.f, x);
  const float soft = x / (1.f + 0.25f * x);
  return std::pow(std::min(soft * 1.25f, 1.f), 1.f / 2.2f);
}

}  // namespace

namespace {
// Per-frame constants of the instrument's primitives, so the per-pixel test does no trigonometry.
struct ToolPrims {
  Eigen::Vector3d a, P;
  JawFrame jaw[2];
  double r_shaft, r_clevis, clevis_len, bound_r;
  Eigen::Vector3d lo, hi;
};

ToolPrims make_prims(const ToolState& tool) {
  const ToolGeometry& g = tool.geometry;
  ToolPrims p;
  p.a = tool.axis_base.normalized();
  p.P = tool.tip_base;
  jaw_frames(tool, &p.jaw[0], &p.jaw[1]);
  p.r_shaft = g.shaft_radius_m;
  p.r_clevis = 0.8 * g.shaft_radius_m;
  p.clevis_len = g.clevis_length_m;
  p.lo = Eigen::Vector3d(0.0, -0.5 * g.jaw_width_m, 0.0);
  p.hi = Eigen::Vector3d(g.jaw_length_m, 0.5 * g.jaw_width_m, g.jaw_thickness_m);
  // Every primitive lies within this distance of the axis line.
  p.bound_r =
      1.01 * std::max(g.shaft_radius_m, g.jaw_length_m * std::sin(0.5 * tool.jaw_angle_rad) +
                                            g.jaw_thickness_m + g.jaw_width_m) +
      1e-4;
  return p;
}

double intersect_prims(const ToolPrims& tp, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                       Material* material, Eigen::Vector3d* normal, double t_min) {
  const Eigen::Vector3d& a = tp.a;
  const Eigen::Vector3d& P = tp.P;
  // Cheap cull: a ray farther than bound_r from the axis line misses everything.
  const Eigen::Vector3d dxa = d.cross(a);
  const double dxa_n = dxa.norm();
  if (dxa_n > 1e-12 && std::abs((P - o).dot(dxa)) / dxa_n > tp.bound_r) {
    if (material) *material = Material::kNone;
    return kInf;
  }
  double best = kInf;
  Material m = Material::kNone;
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ(), nb = Eigen::Vector3d::UnitZ();
  // Shaft: radius r from the clevis back along the axis.
  double t = ray_cylinder(o, d, P, a, tp.r_shaft, -kShaftLength, -tp.clevis_len, t_min, &n);
  if (t < best) best = t, m = Material::kShaft, nb = n;
  t = ray_disc(o, d, P - tp.clevis_len * a, a, tp.r_clevis, tp.r_shaft, t_min);
  if (t < best) best = t, m = Material::kShaft, nb = a;
  t = ray_cylinder(o, d, P, a, tp.r_clevis, -tp.clevis_len, 0.0, t_min, &n);
  if (t < best) best = t, m = Material::kClevis, nb = n;
  for (int k = 0; k < 2; ++k) {
    // Jaw k spans [0, L] along its direction, the jaw width across the hinge axis, and its
    // thickness on its own side of the closing plane (so closed jaws meet on the axis).
    t = ray_box(o, d, P, tp.jaw[k].axes, tp.lo, tp.hi, t_min, &n);
    if (t < best) best = t, m = Material::kJaw, nb = n;
  }
  // Ball at the pivot so the hinge looks closed.
  {
    const Eigen::Vector3d oc = o - P;
    const double B = oc.dot(d), C = oc.squaredNorm() - tp.r_clevis * tp.r_clevis,
                 A = d.squaredNorm();
    const double disc = B * B - A * C;
    if (disc >= 0) {
      const double tt = (-B - std::sqrt(disc)) / A;
      if (tt > t_min && tt < best)
        best = tt, m = Material::kClevis, nb = (oc + tt * d).normalized();
    }
  }
  if (material) *material = m;
  if (normal) *normal = nb;
  return best;
}
}  // namespace

double intersect_tool(const ToolState& tool, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      Material* material, Eigen::Vector3d* normal, double t_min) {
  return intersect_prims(make_prims(tool), o, d, material, normal, t_min);
}

ToolState transform_tool(const ToolState& tool, const Eigen::Matrix4d& T) {
  ToolState out = tool;
  out.tip_base = core::transform_point(T, tool.tip_base);
  out.axis_base = T.topLeftCorner<3, 3>() * tool.axis_base;
  // roll is defined relative to a frame built from the axis and a reference vector; carry the
  // hinge direction exactly by re-deriving the roll in the new frame.
  JawFrame j1, j2;
  jaw_frames(tool, &j1, &j2);
  const Eigen::Vector3d h_new = T.topLeftCorner<3, 3>() * j1.axes.col(1);
  const Eigen::Vector3d a = out.axis_base.normalized();
  const Eigen::Vector3d ref =
      std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d h0 = a.cross(ref).normalized();
  const Eigen::Vector3d o0 = a.cross(h0);
  out.roll_rad = std::atan2(h_new.dot(o0), h_new.dot(h0));
  return out;
}

Renderer::Renderer(const RenderOptions& options) : options_(options) {
  const int H = options_.camera.height, W = options_.camera.width;
  zbuf_.create(H, W, CV_32F);
  tri_.create(H, W, CV_32S);
  bary_.create(H, W, CV_32FC2);
  mat_.create(H, W, CV_8U);
  normal_.create(H, W, CV_32FC3);
  linear_.create(H, W, CV_32FC3);
}

void Renderer::rasterize(const Phantom& ph) {
  const auto& cam = options_.camera;
  const int H = cam.height, W = cam.width;
  const float fx = cam.fx, fy = cam.fy, cx = cam.cx, cy = cam.cy;
  const int ntri = static_cast<int>(ph.triangles.size());
  // Bands of rows per worker; each worker walks all triangles but only fills its band.
  const int bands = std::max(1, cv::getNumThreads()) * 2;
  cv::parallel_for_(cv::Range(0, bands), [&](const cv::Range& rr) {
    for (int b = rr.start; b < rr.end; ++b) {
      const int y_lo = H * b / bands, y_hi = H * (b + 1) / bands - 1;
      for (int ti = 0; ti < ntri; ++ti) {
        const Eigen::Vector3i& tr = ph.triangles[ti];
        const Eigen::Vector3f& A = v_cam_[tr[0]];
        const Eigen::Vector3f& B = v_cam_[tr[1]];
        const Eigen::Vector3f& C = v_cam_[tr[2]];
        if (A.z() < kNear || B.z() < kNear || C.z() < kNear) continue;
        const Eigen::Vector2f& a = v_px_[tr[0]];
        const Eigen::Vector2f& bb = v_px_[tr[1]];
        const Eigen::Vector2f& c = v_px_[tr[2]];
        const float minx = std::min({a.x(), bb.x(), c.x()}),
                    maxx = std::max({a.x(), bb.x(), c.x()});
        const float miny = std::min({a.y(), bb.y(), c.y()}),
                    maxy = std::max({a.y(), bb.y(), c.y()});
        int x0 = std::max(0, static_cast<int>(std::ceil(minx)));
        int x1 = std::min(W - 1, static_cast<int>(std::floor(maxx)));
        int y0 = std::max(y_lo, static_cast<int>(std::ceil(miny)));
        int y1 = std::min(y_hi, static_cast<int>(std::floor(maxy)));
        if (x0 > x1 || y0 > y1) continue;
        const float area = (bb.x() - a.x()) * (c.y() - a.y()) - (bb.y() - a.y()) * (c.x() - a.x());
        if (std::abs(area) < 1e-12f) continue;
        const float inv_area = 1.f / area;
        const float iza = 1.f / A.z(), izb = 1.f / B.z(), izc = 1.f / C.z();
        for (int y = y0; y <= y1; ++y) {
          float* zrow = zbuf_.ptr<float>(y);
          int* trow = tri_.ptr<int>(y);
          cv::Vec2f* brow = bary_.ptr<cv::Vec2f>(y);
          for (int x = x0; x <= x1; ++x) {
            // Screen-space barycentrics at the pixel centre (integer coordinates, as K maps).
            const float w1 =
                ((x - a.x()) * (c.y() - a.y()) - (y - a.y()) * (c.x() - a.x())) * inv_area;
            const float w2 =
                ((bb.x() - a.x()) * (y - a.y()) - (bb.y() - a.y()) * (x - a.x())) * inv_area;
            const float w0 = 1.f - w1 - w2;
            const float eps = -1e-6f;
            if (w0 < eps || w1 < eps || w2 < eps) continue;
            // 1/z is affine in screen space: exact z-depth of the planar triangle.
            const float iz = w0 * iza + w1 * izb + w2 * izc;
            const float z = 1.f / iz;
            if (z >= zrow[x]) continue;
            zrow[x] = z;
            trow[x] = ti;
            brow[x] = cv::Vec2f(w1 * izb * z, w2 * izc * z);
          }
        }
      }
    }
  });
  (void)fx, (void)fy, (void)cx, (void)cy;
}

void Renderer::cast_tool(const ToolState& tc) {
  const auto& cam = options_.camera;
  const int H = cam.height, W = cam.width;
  // Screen bbox of the instrument: project the shaft segment clipped to the near plane.
  const Eigen::Vector3d a = tc.axis_base.normalized();
  const Eigen::Vector3d tip_end = tc.tip_base + (tc.geometry.jaw_length_m + 0.002) * a;
  Eigen::Vector3d back = tc.tip_base - kShaftLength * a;
  const double zn = 0.004;
  Eigen::Vector3d p0 = tip_end, p1 = back;
  if (p0.z() < zn && p1.z() < zn) return;
  if (p0.z() < zn) p0 = p1 + (p0 - p1) * ((zn - p1.z()) / (p0.z() - p1.z()));
  if (p1.z() < zn) p1 = p0 + (p1 - p0) * ((zn - p0.z()) / (p1.z() - p0.z()));
  const double zmin = std::min(p0.z(), p1.z());
  const double rad_px = (tc.geometry.jaw_length_m + tc.geometry.shaft_radius_m) * cam.fx / zmin + 2;
  const Eigen::Vector2d u0(cam.fx * p0.x() / p0.z() + cam.cx, cam.fy * p0.y() / p0.z() + cam.cy);
  const Eigen::Vector2d u1(cam.fx * p1.x() / p1.z() + cam.cx, cam.fy * p1.y() / p1.z() + cam.cy);
  const int x0 = std::max(0, static_cast<int>(std::min(u0.x(), u1.x()) - rad_px));
  const int x1 = std::min(W - 1, static_cast<int>(std::max(u0.x(), u1.x()) + rad_px));
  const int y0 = std::max(0, static_cast<int>(std::min(u0.y(), u1.y()) - rad_px));
  const int y1 = std::min(H - 1, static_cast<int>(std::max(u0.y(), u1.y()) + rad_px));
  if (x0 > x1 || y0 > y1) return;
  const ToolPrims prims = make_prims(tc);
  cv::parallel_for_(cv::Range(y0, y1 + 1), [&](const cv::Range& rr) {
    for (int y = rr.start; y < rr.end; ++y) {
      float* zrow = zbuf_.ptr<float>(y);
      uint8_t* mrow = mat_.ptr<uint8_t>(y);
      cv::Vec3f* nrow = normal_.ptr<cv::Vec3f>(y);
      for (int x = x0; x <= x1; ++x) {
        // Ray with d.z = 1, so the ray parameter is the z-depth.
        const Eigen::Vector3d d((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1.0);
        Material m;
        Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
        const double t = intersect_prims(prims, Eigen::Vector3d::Zero(), d, &m, &n, kNear);
        if (t < zrow[x]) {
          zrow[x] = static_cast<float>(t);
          mrow[x] = static_cast<uint8_t>(m);
          nrow[x] = cv::Vec3f(n.x(), n.y(), n.z());
        }
      }
    }
  });
}

void Renderer::shade(const Phantom& ph, const ToolState* tc, cv::Mat& lin) {
  const auto& cam = options_.camera;
  const auto& o = options_;
  const int H = cam.height, W = cam.width;
  const int T = ph.albedo.rows;
  const double ref2 = o.light_ref_distance_m * o.light_ref_distance_m;
  // Tangent directions of the phantom's texture axes, in the cam frame (for bump mapping).
  JawFrame jf[2];
  if (tc) jaw_frames(*tc, &jf[0], &jf[1]);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rr) {
    for (int y = rr.start; y < rr.end; ++y) {
      const uint8_t* mrow = mat_.ptr<uint8_t>(y);
      const float* zrow = zbuf_.ptr<float>(y);
      cv::Vec3f* out = lin.ptr<cv::Vec3f>(y);
      for (int x = 0; x < W; ++x) {
        const Material m = static_cast<Material>(mrow[x]);
        if (m == Material::kNone) {
          out[x] = cv::Vec3f(0, 0, 0);
          continue;
        }
        const float z = zrow[x];
        const Eigen::Vector3f p((x - cam.cx) / cam.fx * z, (y - cam.cy) / cam.fy * z, z);
        const float r2 = p.squaredNorm();
        const Eigen::Vector3f l = -p / std::sqrt(r2);  // towards the light (= towards the eye)
        Eigen::Vector3f n;
        cv::Vec3f albedo;
        float ks, shin;
        if (m == Material::kTissue) {
          const int ti = tri_.at<int>(y, x);
          const cv::Vec2f b = bary_.at<cv::Vec2f>(y, x);
          const Eigen::Vector3i& tr = ph.triangles[ti];
          const float b0 = 1.f - b[0] - b[1];
          n = (b0 * n_cam_[tr[0]] + b[0] * n_cam_[tr[1]] + b[1] * n_cam_[tr[2]]).normalized();
          const Eigen::Vector2f uv = b0 * ph.uv[tr[0]] + b[0] * ph.uv[tr[1]] + b[1] * ph.uv[tr[2]];
          const float tx = std::clamp(uv.x() * (T - 1), 0.f, T - 1.001f);
          const float ty = std::clamp(uv.y() * (T - 1), 0.f, T - 1.001f);
          const int ix = static_cast<int>(tx), iy = static_cast<int>(ty);
          const float ax = tx - ix, ay = ty - iy;
          auto bil3 = [&](const cv::Mat& M) {
            return M.at<cv::Vec3f>(iy, ix) * (1 - ax) * (1 - ay) +
                   M.at<cv::Vec3f>(iy, ix + 1) * ax * (1 - ay) +
                   M.at<cv::Vec3f>(iy + 1, ix) * (1 - ax) * ay +
                   M.at<cv::Vec3f>(iy + 1, ix + 1) * ax * ay;
          };
          albedo = bil3(ph.albedo);
          const cv::Vec2f bump = ph.bump.at<cv::Vec2f>(iy, ix);
          // Texture u/v run along the mesh's grid axes: the first and the G-th vertex neighbours.
          const int G = ph.grid;
          const int v0 = tr[0];
          const int vx = (v0 % G) + 1 < G ? v0 + 1 : v0 - 1;
          const int vy = v0 + G < G * G ? v0 + G : v0 - G;
          Eigen::Vector3f tu = (v_cam_[vx] - v_cam_[v0]).normalized();
          Eigen::Vector3f tv = (v_cam_[vy] - v_cam_[v0]).normalized();
          if (vx < v0) tu = -tu;
          if (vy < v0) tv = -tv;
          n = (n - bump[0] * tu - bump[1] * tv).normalized();
          ks = static_cast<float>(o.tissue_specular) * ph.specular.at<float>(iy, ix);
          shin = static_cast<float>(o.tissue_shininess);
        } else {
          const cv::Vec3f nn = normal_.at<cv::Vec3f>(y, x);
          n = Eigen::Vector3f(nn[0], nn[1], nn[2]);
          if (m == Material::kShaft) {
            albedo = cv::Vec3f(0.030f, 0.030f, 0.034f);
            ks = 0.28f, shin = 45.f;
          } else {
            // Brushed/serrated steel: stripes across the jaws.
            float stripe = 1.f;
            if (m == Material::kJaw && tc) {
              const Eigen::Vector3f rel = p - tc->tip_base.cast<float>();
              const float s = rel.dot(tc->axis_base.cast<float>());
              stripe = 0.75f + 0.25f * std::cos(s * 2.f * static_cast<float>(M_PI) / 0.0009f);
            }
            albedo = cv::Vec3f(0.42f, 0.43f, 0.46f) * stripe;
            ks = 1.1f, shin = 35.f;
          }
        }
        if (n.dot(l) < 0) n = -n;  // two-sided
        const float ndl = std::max(0.f, n.dot(l));
        const float irradiance = static_cast<float>(o.light_power * ref2) / r2;
        // Coaxial light: the half vector is the view direction, so the lobe is ndl^shininess
        // (negligible below ndl = 0.7 for the glossy exponents used here).
        const float ndl2 = ndl * ndl;
        const float spec = ks * ((ndl > 0.7f ? std::pow(ndl, shin) : 0.f) + 0.08f * ndl2 * ndl2);
        cv::Vec3f c;
        for (int k = 0; k < 3; ++k)
          c[k] = (albedo[k] * (ndl + static_cast<float>(o.ambient)) + spec) * irradiance *
                 o.light_tint[k];
        out[x] = c;
      }
    }
  });
}

void Renderer::render(const Phantom& ph, const ToolState* tool, const Eigen::Matrix4d& T_base_cam,
                      std::uint64_t noise_seed, RenderOutput& out, bool want_surface) {
  const auto& cam = options_.camera;
  const int H = cam.height, W = cam.width;
  const Eigen::Matrix4d T_cam_base = core::inverse(T_base_cam);
  const Eigen::Matrix3f R = T_cam_base.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_cam_base.topRightCorner<3, 1>().cast<float>();
  const size_t nv = ph.vertices_base.size();
  v_cam_.resize(nv);
  n_cam_.resize(nv);
  v_px_.resize(nv);
  // Vertex transform in double for the positions (they feed the depth), float is enough after.
  const Eigen::Matrix3d Rd = T_cam_base.topLeftCorner<3, 3>();
  const Eigen::Vector3d td = T_cam_base.topRightCorner<3, 1>();
  cv::parallel_for_(cv::Range(0, static_cast<int>(nv)), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      const Eigen::Vector3d pc = Rd * ph.vertices_base[i].cast<double>() + td;
      v_cam_[i] = pc.cast<float>();
      n_cam_[i] = R * ph.normals_base[i];
      v_px_[i] = Eigen::Vector2f(static_cast<float>(cam.fx * pc.x() / pc.z() + cam.cx),
                                 static_cast<float>(cam.fy * pc.y() / pc.z() + cam.cy));
    }
  });
  (void)t;
  zbuf_.setTo(std::numeric_limits<float>::infinity());
  tri_.setTo(-1);
  rasterize(ph);
  mat_.setTo(0);
  mat_.setTo(static_cast<int>(Material::kTissue), tri_ >= 0);
  ToolState tool_cam;
  if (tool && tool->visible) {
    tool_cam = transform_tool(*tool, T_cam_base);
    cast_tool(tool_cam);
  }
  shade(ph, tool && tool->visible ? &tool_cam : nullptr, linear_);

  // Lens and sensor: vignetting + field stop, blur, noise, tone curve.
  const auto& o = options_;
  const float rad = static_cast<float>(o.field_stop_radius * W);
  if (o.blur_sigma_px > 0) cv::GaussianBlur(linear_, linear_, cv::Size(0, 0), o.blur_sigma_px);
  out.image.create(H, W, CV_8UC3);
  cv::RNG rng(noise_seed ? noise_seed : 1);
  noise_.create(H, W, CV_32FC3);
  if (o.noise) rng.fill(noise_, cv::RNG::NORMAL, 0.0, 1.0);
  // Tone curve as a table over linear radiance [0, 4).
  constexpr int kLut = 4096;
  constexpr float kLutMax = 4.f;
  if (tone_lut_.empty()) {
    tone_lut_.resize(kLut + 1);
    for (int i = 0; i <= kLut; ++i) tone_lut_[i] = srgb_encode(kLutMax * i / kLut);
  }
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rr) {
    for (int y = rr.start; y < rr.end; ++y) {
      const cv::Vec3f* in = linear_.ptr<cv::Vec3f>(y);
      const cv::Vec3f* nz = noise_.ptr<cv::Vec3f>(y);
      cv::Vec3b* px = out.image.ptr<cv::Vec3b>(y);
      for (int x = 0; x < W; ++x) {
        float gain = static_cast<float>(o.exposure);
        if (rad > 0) {
          const float dx = x - static_cast<float>(cam.cx), dy = y - static_cast<float>(cam.cy);
          const float rho = std::sqrt(dx * dx + dy * dy) / rad;
          const float edge = std::clamp((1.f - rho) * rad / 1.5f, 0.f, 1.f);  // ~1.5 px soft edge
          gain *= (1.f - static_cast<float>(o.vignette) * rho * rho) * edge;
        }
        for (int k = 0; k < 3; ++k) {
          const float lin = std::clamp(in[x][k] * gain, 0.f, kLutMax) * (kLut / kLutMax);
          float v = tone_lut_[static_cast<int>(lin)];
          if (o.noise && gain > 0)
            v += nz[x][k] *
                 static_cast<float>(o.read_noise + o.shot_noise * std::sqrt(std::max(v, 0.f)));
          px[x][k] = cv::saturate_cast<uint8_t>(v * 255.f);
        }
      }
    }
  });

  // Ground truth.
  out.depth.create(H, W, CV_32F);
  out.tip_mask.create(H, W, CV_8U);
  out.tool_mask.create(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const float* z = zbuf_.ptr<float>(y);
    const uint8_t* m = mat_.ptr<uint8_t>(y);
    float* d = out.depth.ptr<float>(y);
    uint8_t* tip = out.tip_mask.ptr<uint8_t>(y);
    uint8_t* tl = out.tool_mask.ptr<uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      d[x] = m[x] == 0 ? 0.f : z[x];
      tip[x] = (m[x] == static_cast<uint8_t>(Material::kClevis) ||
                m[x] == static_cast<uint8_t>(Material::kJaw))
                   ? 255
                   : 0;
      tl[x] = m[x] >= static_cast<uint8_t>(Material::kShaft) ? 255 : 0;
    }
  }
  if (want_surface) {
    out.surface_base.create(H, W, CV_32FC3);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const float z = out.depth.at<float>(y, x);
        const Eigen::Vector3d pc((x - cam.cx) / cam.fx * z, (y - cam.cy) / cam.fy * z, z);
        Eigen::Vector3d pb = core::transform_point(T_base_cam, pc);
        if (z == 0.f) pb.setZero();
        // The tissue hit is re-derived from the mesh (barycentric blend of base vertices), which
        // is where the renderer drew it; for the tool the cam-frame ray point is used.
        if (mat_.at<uint8_t>(y, x) == static_cast<uint8_t>(Material::kTissue)) {
          const cv::Vec2f b = bary_.at<cv::Vec2f>(y, x);
          const Eigen::Vector3i& tr = ph.triangles[tri_.at<int>(y, x)];
          pb = ((1.f - b[0] - b[1]) * ph.vertices_base[tr[0]] + b[0] * ph.vertices_base[tr[1]] +
                b[1] * ph.vertices_base[tr[2]])
                   .cast<double>();
        }
        out.surface_base.at<cv::Vec3f>(y, x) = cv::Vec3f(pb.x(), pb.y(), pb.z());
      }
  }
}

}  // namespace lapfov::sim
