// libFuzzer target: data::read_pose_csv on arbitrary file bytes. Every accepted row must be a
// finite rigid transform with a finite time, as the reader documents.
#include <cmath>
#include <stdexcept>

#include <Eigen/Core>

#include "fuzz_input.hpp"
#include "lapfov/data/pose_import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const lapfov::fuzz::InputFile file("poses.csv");
  using lapfov::fuzz::require;
  try {
    for (const lapfov::data::TimedPose& p : lapfov::data::read_pose_csv(file.write(data, size))) {
      require(std::isfinite(p.t_s), "finite time");
      require(p.T_base_ee.allFinite(), "finite pose");
      const Eigen::Matrix3d R = p.T_base_ee.topLeftCorner<3, 3>();
      require((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3, "rotation");
    }
  } catch (const std::invalid_argument&) {
    // data::DataError: refused as documented.
  } catch (const std::exception& e) {
    lapfov::fuzz::unexpected_exception(e);
  }
  return 0;
}
