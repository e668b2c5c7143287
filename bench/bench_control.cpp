// Control-period cost. The servo tick (fixed-size Eigen, closed-form 2x2/4x4 inverses) is timed
// against the same math written the obvious way: dynamic-size Eigen matrices and SVD-based
// pseudo-inverses (what a first port from MATLAB/numpy looks like). Both compute the same twist
// (checked before timing). Run: build*/bin/bench_control --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cstdio>
#include <cstdlib>

#include "lapfov/control/control_period.hpp"
#include "lapfov/core/linalg.hpp"
#include "servo_fixture.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

namespace {

struct Fixture {
  Scene scene = make_scene(0.3, -0.2, 0.13);
  ServoInput in;
  Fixture() {
    scene.model.orientation = OrientationMode::kMrc;
    in = measure(scene, scene.T_base_cam0 * core::inverse(scene.model.T_ee_cam));
  }
};

Eigen::MatrixXd pinv_dynamic(const Eigen::MatrixXd& A) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  Eigen::VectorXd s = svd.singularValues();
  for (int i = 0; i < s.size(); ++i) s(i) = s(i) > 1e-10 * s(0) ? 1.0 / s(i) : 0.0;
  return svd.matrixV() * s.asDiagonal() * svd.matrixU().transpose();
}

// The same tick as servo_tick (full Jacobian, MRC), dynamic sizes and SVD pseudo-inverses.
Eigen::VectorXd naive_tick(const ServoModel& m, const ServoInput& in) {
  const Eigen::MatrixXd T_base_cam = in.T_base_ee * m.T_ee_cam;
  const Eigen::MatrixXd R = T_base_cam.topLeftCorner(3, 3);
  const Eigen::VectorXd o = T_base_cam.topRightCorner(3, 1);
  const Eigen::VectorXd p_tr = R.transpose() * (m.p_base_trocar - o);
  const Eigen::VectorXd e_r = -p_tr.head(2);
  const double L = -p_tr(2);
  const double x = (in.tip_px.x() - m.camera.cx) / m.camera.fx;
  const double y = (in.tip_px.y() - m.camera.cy) / m.camera.fy;
  Eigen::VectorXd e_p(2);
  e_p << x - (in.target_px.x() - m.camera.cx) / m.camera.fx,
      y - (in.target_px.y() - m.camera.cy) / m.camera.fy;
  const double Z = in.tip_depth_m;
  Eigen::MatrixXd Lp(2, 6);
  Lp << -1 / Z, 0, x / Z, x * y, -(1 + x * x), y, 0, -1 / Z, y / Z, 1 + y * y, -x * y, -x;
  Eigen::MatrixXd Jde = Eigen::MatrixXd::Zero(6, 4);
  Jde(2, 0) = m.gains.insertion_unit_m;
  Eigen::Vector3d t(0, 0, -L);
  Jde.block(0, 1, 3, 3) = core::skew(t);
  Jde.block(3, 1, 3, 3) = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::MatrixXd Jfov = Lp * Jde;
  const Eigen::MatrixXd Jfov_p = pinv_dynamic(Jfov);
  const Eigen::MatrixXd N = Eigen::MatrixXd::Identity(4, 4) - Jfov_p * Jfov;
  const double theta = -core::polar_decomposition(in.A_cam_to_nls).phi;
  Eigen::VectorXd s = Eigen::VectorXd::Zero(6);
  s(2) = -m.gains.k_d * (in.tip_depth_m - in.target_depth_m);
  s(5) = -m.gains.k_theta * theta;
  Eigen::VectorXd u =
      -(Eigen::VectorXd(m.gains.K_s).asDiagonal() * (Jfov_p * e_p)) - N * (pinv_dynamic(Jde) * s);
  u(0) *= m.gains.insertion_unit_m;
  Eigen::VectorXd tw(6);
  tw << -m.gains.K_r.cwiseProduct(e_r), u;
  const Eigen::Vector3d v = tw.head(3), w = tw.tail(3);
  const Eigen::Vector3d p_rcm = o + R.col(2) * p_tr(2);
  const Eigen::Vector3d r = R.transpose() * (in.T_base_ee.topRightCorner<3, 1>() - p_rcm);
  Eigen::VectorXd out(6);
  out << R * (v + w.cross(r)), R * w;
  return out;
}

void check_same_result() {
  Fixture f;
  ServoData d;
  servo_tick(f.scene.model, d, f.in);
  const double diff = (naive_tick(f.scene.model, f.in) - d.twist_base_ee).norm();
  if (!(diff < 1e-9 * (1.0 + d.twist_base_ee.norm()))) {
    std::fprintf(stderr, "bench_control: naive and fixed-size ticks disagree by %g\n", diff);
    std::exit(1);
  }
}

void BM_ServoTick_FixedSize(benchmark::State& st) {
  Fixture f;
  ServoData d;
  for (auto _ : st) {
    f.in.tip_px.x() += 1e-9;  // defeat hoisting
    benchmark::DoNotOptimize(servo_tick(f.scene.model, d, f.in));
    benchmark::DoNotOptimize(d.twist_base_ee.data());
  }
}
BENCHMARK(BM_ServoTick_FixedSize);

void BM_ServoTick_NaiveDynamicSvd(benchmark::State& st) {
  Fixture f;
  for (auto _ : st) {
    f.in.tip_px.x() += 1e-9;
    Eigen::VectorXd tw = naive_tick(f.scene.model, f.in);
    benchmark::DoNotOptimize(tw.data());
  }
}
BENCHMARK(BM_ServoTick_NaiveDynamicSvd);

void BM_AffineFitReferenceGrid49(benchmark::State& st) {
  Fixture f;
  const ReferencePoints ref =
      reference_grid(Vec3::Zero(), Vec3::UnitZ(), f.scene.T_base_cam0, 7, 0.02);
  for (auto _ : st) {
    const AffineFit fit = affine_between_views(f.scene.T_base_cam0, f.scene.model.T_base_nls, ref);
    benchmark::DoNotOptimize(fit.A.data());
  }
}
BENCHMARK(BM_AffineFitReferenceGrid49);

void BM_Ur5Jacobian(benchmark::State& st) {
  const Ur5Model ur5;
  Vec6 q(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
  for (auto _ : st) {
    q(0) += 1e-9;
    const Mat6 J = ur5_jacobian(ur5, q);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_Ur5Jacobian);

void BM_SafetyStep(benchmark::State& st) {
  SafetyLimiter lim{SafetyLimits{}};
  SafetyInput in;
  in.q_rad = Vec6(0.0, -1.3, 1.6, -1.9, -1.57, 0.0);
  in.J_base_ee = ur5_jacobian(Ur5Model{}, in.q_rad);
  in.twist_base_ee << 0.01, 0.02, -0.01, 0.05, 0.1, -0.02;
  for (auto _ : st) {
    const SafetyOutput out = lim.step(in);
    benchmark::DoNotOptimize(out.twist_base_ee.data());
  }
}
BENCHMARK(BM_SafetyStep);

// The whole control period, the very function deploy and servo_sim run every tick:
// control::control_period (affine fit of the reference plane, servo tick, J(q), limiter with DLS).
void BM_ControlPeriod(benchmark::State& st) {
  PeriodFixture p;
  ControlData data{SafetyLimits{}};
  for (auto _ : st) {
    p.m.tip_px.x() += 1e-9;
    const ControlOutput out = control_period(p.model, data, p.state, p.m);
    benchmark::DoNotOptimize(out.safety.twist_base_ee.data());
  }
}
BENCHMARK(BM_ControlPeriod);

}  // namespace

int main(int argc, char** argv) {
  check_same_result();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
