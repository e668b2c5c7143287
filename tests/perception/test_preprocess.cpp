// The network input conversion shared by training and inference: channel order, scale, layout,
// area resize, and the segmentation training path agreeing with inference.
#include <random>

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <opencv2/imgproc.hpp>

#include "lapfov/perception/augment.hpp"
#include "lapfov/perception/preprocess.hpp"

namespace lp = lapfov::perception;

namespace {

// Pixel (r, c) holds R, G, B values that differ per channel and per position.
cv::Vec3b pattern(int r, int c) {
  return {static_cast<uchar>(10 + 3 * r + c), static_cast<uchar>(100 + 5 * r + c),
          static_cast<uchar>(200 + 7 * r + c)};
}

}  // namespace

TEST(Preprocess, ChannelsStayInRgbOrderScaledToUnitRange) {
  cv::Mat rgb(2, 3, CV_8UC3);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) rgb.at<cv::Vec3b>(r, c) = pattern(r, c);
  rgb.at<cv::Vec3b>(1, 2) = {0, 128, 255};
  const torch::Tensor x = lp::rgb_to_tensor(rgb, 3, 2);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{1, 3, 2, 3}));
  EXPECT_EQ(x.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(x.is_contiguous());
  const auto a = x.accessor<float, 4>();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(r, c);
      for (int ch = 0; ch < 3; ++ch)  // channel 0 is the Mat's first byte: R
        EXPECT_NEAR(a[0][ch][r][c], p[ch] / 255.0, 1e-6)
            << "pixel " << r << "," << c << " ch " << ch;
    }
  EXPECT_FLOAT_EQ(a[0][0][1][2], 0.0f);
  EXPECT_FLOAT_EQ(a[0][2][1][2], 1.0f);
}

TEST(Preprocess, ResizesWithAreaAveraging) {
  // 4x4 -> 2x2: every output pixel is the mean of its 2x2 block.
  cv::Mat rgb(4, 4, CV_8UC3);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      const int block = 2 * (r / 2) + c / 2, in_block = 2 * (r % 2) + c % 2;
      rgb.at<cv::Vec3b>(r, c) = {static_cast<uchar>(20 * block + 4 * in_block),
                                 static_cast<uchar>(100 + 20 * block + 4 * in_block),
                                 static_cast<uchar>(180 + 8 * block)};
    }
  const torch::Tensor x = lp::rgb_to_tensor(rgb, 2, 2);
  const auto a = x.accessor<float, 4>();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) {
      const int block = 2 * r + c;
      EXPECT_NEAR(a[0][0][r][c], (20 * block + 6) / 255.0, 1e-6);  // mean of +0, 4, 8, 12
      EXPECT_NEAR(a[0][1][r][c], (100 + 20 * block + 6) / 255.0, 1e-6);
      EXPECT_NEAR(a[0][2][r][c], (180 + 8 * block) / 255.0, 1e-6);
    }
}

TEST(Preprocess, CopiesNonContiguousImagesAndOwnsItsData) {
  cv::Mat big(6, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) big.at<cv::Vec3b>(2 + r, 4 + c) = pattern(r, c);
  torch::Tensor x;
  {
    const cv::Mat roi = big(cv::Rect(4, 2, 3, 2)).clone()(cv::Rect(0, 0, 3, 2));
    x = lp::rgb_to_tensor(big(cv::Rect(4, 2, 3, 2)), 3, 2);
    EXPECT_TRUE(torch::equal(x, lp::rgb_to_tensor(roi, 3, 2)));
  }
  big.setTo(cv::Scalar(0, 0, 0));
  const auto a = x.accessor<float, 4>();
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(a[0][ch][1][2], pattern(1, 2)[ch] / 255.0, 1e-6);
}

TEST(Preprocess, RejectsOtherImageTypes) {
  EXPECT_THROW(lp::rgb_to_tensor(cv::Mat(2, 2, CV_8UC1), 2, 2), std::invalid_argument);
  EXPECT_THROW(lp::rgb_to_tensor(cv::Mat(2, 2, CV_32FC3), 2, 2), std::invalid_argument);
  EXPECT_THROW(lp::rgb_to_tensor(cv::Mat(), 2, 2), std::invalid_argument);
  EXPECT_THROW(lp::rgb_to_tensor(cv::Mat(2, 2, CV_8UC3), 0, 2), std::invalid_argument);
  EXPECT_THROW(lp::float_rgb_to_tensor(cv::Mat(2, 2, CV_8UC3)), std::invalid_argument);
}

TEST(Preprocess, SegmentationTrainingInputMatchesInference) {
  // Without augmentation a training sample is exactly the inference input.
  cv::Mat rgb(64, 96, CV_8UC3);
  cv::randu(rgb, 0, 256);
  const cv::Mat mask = cv::Mat::zeros(64, 96, CV_8UC1);
  lp::AugmentOptions none;
  none.enabled = false;
  std::mt19937_64 rng(0);
  const lp::AugmentedSample s = lp::augment_sample(rgb, mask, 32, 64, none, rng);
  EXPECT_TRUE(torch::equal(lp::float_rgb_to_tensor(s.image), lp::rgb_to_tensor(rgb, 64, 32)));
}

// A network's per-pixel map back at the image's size: the very values at the network's size,
// torch's bilinear interpolation (align_corners = false) at another; not a [H,W] float tensor:
// refused.
TEST(Preprocess, MapToImageCopiesOrResizesAsInterpolate) {
  torch::manual_seed(3);
  const torch::Tensor m = torch::rand({16, 20});
  const cv::Mat same = lapfov::perception::map_to_image(m, {20, 16});
  ASSERT_EQ(same.size(), cv::Size(20, 16));
  EXPECT_EQ(same.at<float>(7, 11), m[7][11].item<float>());
  const cv::Mat up = lapfov::perception::map_to_image(m, {50, 40});
  const torch::Tensor ref =
      torch::nn::functional::interpolate(m.view({1, 1, 16, 20}),
                                         torch::nn::functional::InterpolateFuncOptions()
                                             .size(std::vector<int64_t>{40, 50})
                                             .mode(torch::kBilinear)
                                             .align_corners(false))[0][0]
          .contiguous();
  const cv::Mat want(40, 50, CV_32FC1, ref.data_ptr<float>());
  EXPECT_LT(cv::norm(up, want, cv::NORM_INF), 1e-5);
  EXPECT_THROW(lapfov::perception::map_to_image(m.view({1, 16, 20}), {20, 16}),
               std::invalid_argument);
  EXPECT_THROW(lapfov::perception::map_to_image(m.to(torch::kInt32), {20, 16}),
               std::invalid_argument);
}
