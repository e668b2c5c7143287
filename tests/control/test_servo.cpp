#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "servo_fixture.hpp"

using namespace lapfov::control;
using namespace lapfov::control::testing;
namespace core = lapfov::core;

namespace {
Vec2 normalised_of(const Mat4& T_base_cam, const Vec3& p_base) {
  const Vec3 p = core::transform_point(core::inverse(T_base_cam), p_base);
  return p.head<2>() / p.z();
}
}  // namespace

TEST(Servo, InteractionMatrixMatchesFiniteDifferences) {
  // Camera moves with body twist xi (in cam): T(h) = T exp(h xi); a static point's normalised
  // coordinates change at L_p xi.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    const Mat4 T =
        core::exp_se3((Vec6() << u(rng), u(rng), u(rng), u(rng), u(rng), u(rng)).finished());
    const Vec3 p_cam(0.4 * u(rng), 0.3 * u(rng), 0.05 + 0.2 * (u(rng) + 1.0));
    const Vec3 p_base = core::transform_point(T, p_cam);
    const auto L =
        point_interaction_matrix(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z(), p_cam.z());
    Eigen::Matrix<double, 2, 6> Ln;
    const double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      Vec6 xi = Vec6::Zero();
      xi(i) = h;
      Ln.col(i) = (normalised_of(T * core::exp_se3(xi), p_base) -
                   normalised_of(T * core::exp_se3(-xi), p_base)) /
                  (2 * h);
    }
    worst = std::max(worst, (L - Ln).norm() / L.norm());
  }
  RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
  EXPECT_LT(worst, 1e-5);
}

TEST(Servo, RcmJacobiansMatchFiniteDifferences) {
  // The 4-dof RCM twist u = [v_z, w] about the rcm origin: J_de u is the camera twist (in cam) and
  // J_fov u (full) the image velocity of the tip.
  Scene s = make_scene();
  ServoData d;
  const Mat4 T_base_ee0 = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
  ASSERT_EQ(servo_tick(s.model, d, measure(s, T_base_ee0)), ServoStatus::kOk);
  const Mat4 T_base_rcm = d.T_base_rcm;
  const Mat4 T_rcm_cam = core::inverse(T_base_rcm) * s.T_base_cam0;
  const double h = 1e-6;
  Eigen::Matrix<double, 2, 4> Jn;
  Eigen::Matrix<double, 6, 4> Jde_n;
  for (int i = 0; i < 4; ++i) {
    Vec6 xi = Vec6::Zero();
    xi(2 + i) = h;  // [v_x v_y v_z w_x w_y w_z]: u occupies entries 2..5
    const Mat4 Tp = T_base_rcm * core::exp_se3(xi) * T_rcm_cam;
    const Mat4 Tm = T_base_rcm * core::exp_se3(-xi) * T_rcm_cam;
    Jn.col(i) = (normalised_of(Tp, s.p_base_tip) - normalised_of(Tm, s.p_base_tip)) / (2 * h);
    // Body twist of the camera, in cam: log(T0^-1 T(h)) / h.
    Jde_n.col(i) = (core::log_se3(core::inverse(s.T_base_cam0) * Tp) -
                    core::log_se3(core::inverse(s.T_base_cam0) * Tm)) /
                   (2 * h);
  }
  // The Jacobians act on u~ = [v_z / insertion_unit_m, w].
  const double unit = s.model.gains.insertion_unit_m;
  Jn.col(0) *= unit;
  Jde_n.col(0) *= unit;
  EXPECT_LT((d.J_fov - Jn).norm() / Jn.norm(), 1e-5);
  // log_se3's translation part is the twist's v only to first order: compare the angular part and
  // the camera-origin velocity (rows 0..2 are v of the cam origin = J_d).
  EXPECT_LT((d.J_de.bottomRows<3>() - Jde_n.bottomRows<3>()).norm(), 1e-6);
  EXPECT_LT((d.J_de.topRows<3>() - Jde_n.topRows<3>()).norm() / d.J_de.norm(), 1e-5);
  // The paper's J_fov keeps only the translational columns of L_p.
  ServoModel paper = s.model;
  paper.jacobian = ImageJacobian::kPaper;
  ServoData dp;
  servo_tick(paper, dp, measure(s, T_base_ee0));
  EXPECT_LT((dp.J_fov - d.L_p.leftCols<3>() * d.J_d).norm(), 1e-15);
}

TEST(Servo, NullSpaceTermIsInvisibleToTheImageTask) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  double worst = 0.0;
  for (ImageJacobian jac : {ImageJacobian::kFull, ImageJacobian::kPaper}) {
    for (int k = 0; k < 200; ++k) {
      Scene s = make_scene(u(rng), u(rng), 0.06 + std::abs(u(rng)));
      s.model.jacobian = jac;
      s.model.gains.insertion_unit_m = k % 2 ? 1.0 : 1e-3;
      ServoData d;
      ServoInput in = measure(s, s.T_base_cam0 * core::inverse(s.model.T_ee_cam));
      in.target_depth_m = 0.05 + std::abs(u(rng));
      in.A_cam_to_nls = core::exp_so3(Vec3(0, 0, u(rng))).topLeftCorner<2, 2>();
      ASSERT_NE(servo_tick(s.model, d, in), ServoStatus::kNonFiniteInput);
      worst = std::max(worst, (d.J_fov * d.u_null).norm());
      worst = std::max(worst, (d.J_fov * d.N).norm());
    }
  }
  RecordProperty("worst_J_fov_times_null", ::testing::PrintToString(worst));
  EXPECT_LT(worst, 1e-9);
}

TEST(Servo, SignsDriveEachErrorTheRightWay) {
  Scene s = make_scene(0.0, 0.0, 0.13);  // tip on the axis, too far (target 0.10)
  ServoData d;
  const Mat4 T_base_ee0 = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
  servo_tick(s.model, d, measure(s, T_base_ee0));
  const Vec3 z_cam = s.T_base_cam0.block<3, 1>(0, 2);
  EXPECT_GT(d.twist_base_cam.head<3>().dot(z_cam), 0.0) << "too far: the scope must advance";
  EXPECT_NEAR(d.twist_base_cam.head<3>().dot(z_cam), s.model.gains.k_d * 0.03, 1e-9);
  // Tip right of the centre: the camera must turn right (about -y_cam... i.e. w_y > 0 in cam).
  Scene r = make_scene(0.2, 0.0, 0.10);
  servo_tick(r.model, d, measure(r, T_base_ee0));
  EXPECT_LT((d.J_fov * d.u_image)(0), 0.0) << "image task must move the tip towards the target";
}

namespace {
struct RunStats {
  double max_rcm_m = 0, final_err_px = 0, final_depth_err_m = 0;
  int v_increases = 0;
  double worst_v_increase = 0;
};

RunStats run_static(Scene& s, double seconds, double rate_hz, const Vec3& rcm_offset) {
  RunStats st;
  ServoData d;
  Mat4 T_base_ee = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
  T_base_ee.topRightCorner<3, 1>() += rcm_offset;
  const double dt = 1.0 / rate_hz;
  double V_prev = 1e300;
  const int n = static_cast<int>(std::lround(seconds * rate_hz));
  for (int k = 0; k < n; ++k) {
    const ServoInput in = measure(s, T_base_ee);
    EXPECT_NE(servo_tick(s.model, d, in), ServoStatus::kNonFiniteInput);
    if (d.lyapunov_V > V_prev) {
      ++st.v_increases;
      st.worst_v_increase = std::max(st.worst_v_increase, d.lyapunov_V - V_prev);
    }
    V_prev = d.lyapunov_V;
    st.max_rcm_m = std::max(st.max_rcm_m, d.e_r_m.norm());
    st.final_err_px = d.e_p_px.norm();
    st.final_depth_err_m = std::abs(d.e_d_m);
    T_base_ee = integrate_flange(T_base_ee, d.twist_base_ee, dt);
  }
  return st;
}
}  // namespace

TEST(Servo, HoldsTheRcmFor10sAt500HzWhileTheImageErrorConverges) {
  for (OrientationMode mode :
       {OrientationMode::kNone, OrientationMode::kIvp, OrientationMode::kMrc}) {
    Scene s = make_scene(0.3, -0.2, 0.13);
    s.model.orientation = mode;
    const RunStats st = run_static(s, 10.0, 500.0, Vec3::Zero());
    RecordProperty(std::string("max_rcm_m_") + to_string(mode),
                   ::testing::PrintToString(st.max_rcm_m));
    RecordProperty(std::string("final_px_") + to_string(mode),
                   ::testing::PrintToString(st.final_err_px));
    EXPECT_LT(st.max_rcm_m, 0.5e-3) << to_string(mode);
    EXPECT_LT(st.final_err_px, 1.0) << to_string(mode);
    // Depth decays, though slower than exp(-k_d t) and not monotonically: the image task's pivots
    // also change the depth, and the null-space projection keeps only the part of the insertion
    // that leaves the tip's pixel alone (see docs/control_derivation.md §5).
    EXPECT_LT(st.final_depth_err_m, 0.03 * std::exp(-0.5 * 0.1 * 10.0)) << to_string(mode);
  }
}

TEST(Servo, RcmErrorDecaysAtK_r) {
  // Start 2 mm off the trocar (sideways): the RCM law v_xy = -K_r e_r makes |e_r(t)| follow
  // e0 exp(-K_r t). Two gains, so a law that ignores the model's K_r (or flips its sign) fails.
  //
  // Tolerance: the servo holds its twist for one period dt and the flange moves exactly under it,
  // so each tick multiplies e_r by (1 - K_r dt), and (1 - K_r dt)^(t/dt) = exp(-K_r t - K_r^2 dt
  // t / 2 - ...): a relative gap of K_r^2 dt t / 2, at most 1 % here (K_r = 1/s, dt = 2 ms,
  // t = 10 s). The image task's pivots about the RCM point move e_r only at second order in the
  // 2 mm offset. 2 % (plus a 1e-9 m floor) bounds both; a gain 10 % off is already ~10 % off
  // at t = 2 s, a flipped sign grows the error.
  for (const double k_r : {0.5, 1.0}) {
    Scene s = make_scene(0.1, 0.1, 0.10);
    s.model.gains.K_r = Vec2(k_r, k_r);
    const Mat3 R = s.T_base_cam0.topLeftCorner<3, 3>();
    Mat4 T_base_ee = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
    T_base_ee.topRightCorner<3, 1>() += R.col(0) * 2e-3;
    const double rate_hz = 500.0, dt = 1.0 / rate_hz;
    ServoData d;
    double e0 = 0.0, worst_rel = 0.0;
    int checked = 0;
    for (int k = 0; k <= 5000; ++k) {
      ASSERT_EQ(servo_tick(s.model, d, measure(s, T_base_ee)), ServoStatus::kOk) << k;
      if (k == 0) {
        e0 = d.e_r_m.norm();
        ASSERT_NEAR(e0, 2e-3, 1e-9);
      }
      if (k % 1000 == 0) {  // t = 0, 2, 4, 6, 8, 10 s
        const double t = k * dt, expected = e0 * std::exp(-k_r * t);
        const double e = d.e_r_m.norm();
        EXPECT_NEAR(e, expected, 0.02 * expected + 1e-9) << "K_r " << k_r << " t " << t;
        worst_rel = std::max(worst_rel, std::abs(e - expected) / expected);
        ++checked;
      }
      T_base_ee = integrate_flange(T_base_ee, d.twist_base_ee, dt);
    }
    EXPECT_EQ(checked, 6);
    RecordProperty("worst_relative_gap_k_r_" + ::testing::PrintToString(k_r),
                   ::testing::PrintToString(worst_rel));
  }
}

TEST(Servo, LyapunovFunctionDecreasesMonotonicallyForAStaticTarget) {
  for (ImageJacobian jac : {ImageJacobian::kFull, ImageJacobian::kPaper}) {
    for (double tx : {0.3, -0.25}) {
      Scene s = make_scene(tx, 0.2, 0.13);
      s.model.jacobian = jac;
      s.model.gains.insertion_unit_m = tx > 0 ? 1e-3 : 1.0;
      const RunStats st = run_static(s, 10.0, 500.0, Vec3::Zero());
      EXPECT_EQ(st.v_increases, 0) << to_string(jac) << " worst increase " << st.worst_v_increase;
      EXPECT_LT(st.final_err_px, 1.0) << to_string(jac);
    }
  }
}

TEST(Servo, RejectsNonFiniteInputWithZeroTwist) {
  Scene s = make_scene();
  ServoData d;
  ServoInput in = measure(s, s.T_base_cam0 * core::inverse(s.model.T_ee_cam));
  in.tip_depth_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(servo_tick(s.model, d, in), ServoStatus::kNonFiniteInput);
  EXPECT_EQ(d.twist_base_ee.norm(), 0.0);
  in.tip_depth_m = 0.001;
  EXPECT_EQ(servo_tick(s.model, d, in), ServoStatus::kTipTooClose);
  EXPECT_EQ(d.twist_base_ee.norm(), 0.0);
}

TEST(Servo, ModelValidation) {
  ServoModel m;
  EXPECT_NO_THROW(m.validate());
  m.gains.k_d = -1;
  EXPECT_THROW(m.validate(), std::invalid_argument);
  EXPECT_THROW(parse_orientation_mode("fancy"), std::invalid_argument);
  EXPECT_EQ(parse_orientation_mode("ivp"), OrientationMode::kIvp);
}

TEST(Servo, RollIntegralAddsToTheProportionalRoll) {
  // Tip on the axis at the target: only the roll task acts, and w_z is in null(J_fov) exactly.
  Scene s = make_scene(0.0, 0.0, 0.10);
  s.model.gains.ki_theta = 0.5;
  const Mat4 T_base_ee = s.T_base_cam0 * core::inverse(s.model.T_ee_cam);
  ServoInput in = measure(s, T_base_ee);
  const double phi = 0.1;
  in.A_cam_to_nls = core::exp_so3(Vec3(0, 0, phi)).topLeftCorner<2, 2>();
  in.dt_s = 0.01;
  ServoData d;
  const Vec3 z_cam = s.T_base_cam0.block<3, 1>(0, 2);
  for (int k = 1; k <= 100; ++k) {
    ASSERT_EQ(servo_tick(s.model, d, in), ServoStatus::kOk);
    const double expected = -(1.0 + 0.5 * k * 0.01) * phi;  // theta* = -phi
    ASSERT_NEAR(d.twist_base_cam.tail<3>().dot(z_cam), expected, 1e-9) << k;
  }
  // Without dt (or with ki = 0) it is the paper's P-law.
  ServoData d0;
  in.dt_s = 0.0;
  servo_tick(s.model, d0, in);
  EXPECT_NEAR(d0.twist_base_cam.tail<3>().dot(z_cam), -phi, 1e-9);
}
