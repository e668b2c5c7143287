// The plots' axis ticks: multiples of one nice step, computed by index so that no rounding piles
// up, and zero labelled "0" (a loop adding the step from a negative start printed "-0").
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <unistd.h>

#include "common/scratch.hpp"
#include "lapfov/app/plot.hpp"

using lapfov::app::axis_ticks;
using lapfov::app::tick_label;

TEST(Plot, TicksAreMultiplesOfANiceStepAndZeroIsZero) {
  const std::vector<double> t = axis_ticks(-0.35, 0.65, 4);  // range 1: step 0.5
  ASSERT_FALSE(t.empty());
  const double step = t[1] - t[0];
  EXPECT_NEAR(step, 0.5, 1e-12);
  bool zero = false;
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_GE(t[i], -0.35);
    EXPECT_LE(t[i], 0.65 + 1e-12);
    EXPECT_NEAR(std::remainder(t[i], step), 0.0, 1e-12) << t[i];
    if (t[i] == 0.0) {
      zero = true;
      EXPECT_FALSE(std::signbit(t[i]));
      EXPECT_EQ(tick_label(t[i]), "0");
    }
  }
  EXPECT_TRUE(zero);
  // Stepping across zero from below gives no tiny residue such as -2.8e-17 in exponent form.
  for (const double v : axis_ticks(-0.9, 0.9, 9))
    EXPECT_TRUE(tick_label(v).find('e') == std::string::npos) << v << " -> " << tick_label(v);
  EXPECT_TRUE(axis_ticks(1.0, 1.0, 4).empty());
  EXPECT_TRUE(axis_ticks(NAN, 1.0, 4).empty());
  EXPECT_EQ(tick_label(0.004), "4.0e-03");
  EXPECT_EQ(tick_label(12.5), "12.5");
}

TEST(Plot, SavesAFigureAndRefusesAnUnwritablePath) {
  lapfov::app::Figure fig;
  fig.title = "t";
  lapfov::app::Panel p;
  p.ylabel = "y";
  p.series.push_back({"s", {0, 1, 2}, {-0.2, 0.0, 0.3}});
  fig.panels.push_back(p);
  const auto path = lapfov::testing::process_temp_dir() / "lapfov_test_plot.png";
  lapfov::app::save_plot(fig, path.string());
  EXPECT_GT(std::filesystem::file_size(path), 1000u);
  std::filesystem::remove(path);
  EXPECT_THROW(lapfov::app::save_plot(fig, "/nonexistent/dir/x.png"), std::runtime_error);
}
