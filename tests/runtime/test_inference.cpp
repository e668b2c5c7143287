// The serving path of the shipped models on rendered phantom frames: the graph optimized for
// inference against the graph as exported, the mask and probability from the logit difference
// against softmax over resized logits, and the tip step with the depth network on its own thread
// against the sequential step.
#include <gtest/gtest.h>

#include <stdexcept>

#include <torch/script.h>
#include <torch/torch.h>
#include <opencv2/imgproc.hpp>

#include "common/seg_model_card.hpp"
#include "lapfov/perception/depth_predictor.hpp"
#include "lapfov/perception/inference.hpp"
#include "lapfov/perception/model_io.hpp"
#include "lapfov/perception/preprocess.hpp"
#include "lapfov/perception/seg_infer.hpp"
#include "lapfov/runtime/tip_step.hpp"
#include "phantom_frames.hpp"

using namespace lapfov;
using perception::GraphMode;

namespace {
const char* kSeg = LAPFOV_SOURCE_DIR "/weights/seg_phantom.pt";
const char* kDepth = LAPFOV_SOURCE_DIR "/weights/robodepth_phantom.pt";

const test::PhantomFrames& frames() {
  static const test::PhantomFrames p = test::sliding_phantom_frames(8, 15.0, 0.002);
  return p;
}
}  // namespace

TEST(Inference, KeepInferenceMemoryTakesOnGlibc) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizer's allocator replaces glibc's: mallopt does not take";
#elif defined(__GLIBC__)
  EXPECT_TRUE(perception::keep_inference_memory());
#else
  EXPECT_FALSE(perception::keep_inference_memory());
#endif
}

// The tip probability is softmax over the logits resized to the image, as it was computed before
// the logit-difference path: the same to float rounding at another size than the model's.
TEST(Inference, TipProbabilityIsSoftmaxOfTheResizedLogits) {
  const auto seg = perception::SegmentationModel::load(kSeg, "cpu", GraphMode::kAsExported);
  perception::ModelCard card;
  torch::jit::Module m = perception::load_torchscript(kSeg, torch::kCPU, &card);
  cv::Mat rgb;
  cv::resize(frames().frames[0].rgb, rgb, {400, 300}, 0, 0, cv::INTER_AREA);
  const cv::Mat p = seg.predict_prob(rgb);
  torch::InferenceMode guard;
  torch::Tensor logits =
      m.forward({perception::rgb_to_tensor(rgb, card.input_width, card.input_height)}).toTensor();
  logits = perception::testing::resize_logits(logits, rgb.rows, rgb.cols);
  const torch::Tensor ref = torch::softmax(logits, 1).select(1, 1)[0].contiguous();
  const cv::Mat want(rgb.rows, rgb.cols, CV_32FC1, ref.data_ptr<float>());
  ASSERT_EQ(p.size(), want.size());
  EXPECT_LT(cv::norm(p, want, cv::NORM_INF), 1e-4);
  // The mask is the probability above one half (the argmax), pixel for pixel but at exact ties.
  const cv::Mat mask = seg.predict_mask(rgb);
  EXPECT_LE(cv::countNonZero(mask != ((want > 0.5f) / 255)), 2);
  EXPECT_GT(cv::countNonZero(mask), 50);  // the phantom's tip is in view
}

// Frozen + optimize_for_inference computes the exported function: the same masks (but for a few
// pixels at the decision boundary) and depth maps to 1e-4 m.
TEST(Inference, OptimizedGraphsMatchTheExportedOnes) {
  const auto seg_a = perception::SegmentationModel::load(kSeg, "cpu", GraphMode::kAsExported);
  const auto seg_o = perception::SegmentationModel::load(kSeg, "cpu", GraphMode::kOptimized);
  const perception::DepthPredictor depth_a(kDepth, "cpu", GraphMode::kAsExported);
  const perception::DepthPredictor depth_o(kDepth, "cpu", GraphMode::kOptimized);
  int tip_pixels = 0;
  for (const data::SourceFrame& f : frames().frames) {
    const cv::Mat pa = seg_a.predict_prob(f.rgb), po = seg_o.predict_prob(f.rgb);
    EXPECT_LT(cv::norm(pa, po, cv::NORM_INF), 1e-3);
    const cv::Mat ma = seg_a.predict_mask(f.rgb);
    EXPECT_LE(cv::countNonZero(ma != seg_o.predict_mask(f.rgb)), 5);
    tip_pixels += cv::countNonZero(ma);
    EXPECT_LT(cv::norm(depth_a.predict(f.rgb), depth_o.predict(f.rgb), cv::NORM_INF), 1e-4);
  }
  EXPECT_GT(tip_pixels, 8 * 50);
}

// The depth network beside the segmenter gives the very same tips and depths as after it (after a
// warm-up, which leaves the tracker alone); a frame both networks refuse throws the segmenter's
// error and leaves the step usable.
TEST(Inference, ConcurrentDepthGivesTheSequentialResults) {
  const auto seg = perception::SegmentationModel::load(kSeg);
  const perception::DepthPredictor depth(kDepth);
  const cv::Size size(frames().cam.width, frames().cam.height);
  runtime::TipStepOptions o = runtime::TipStepOptions::online(40.0, size);
  runtime::TipStep concurrent(o, &seg, &depth);
  o.concurrent_depth = false;
  runtime::TipStep sequential(o, &seg, &depth);
  concurrent.warm_up(size);  // black frames through both networks; the tracker is not touched
  int found = 0;
  for (const data::SourceFrame& f : frames().frames) {
    const runtime::TipResult a = concurrent.process(f), b = sequential.process(f);
    ASSERT_EQ(a.found, b.found);
    EXPECT_EQ(a.px, b.px);
    if (a.found) {
      EXPECT_EQ(a.depth_m, b.depth_m);
    }
    found += a.found;
  }
  EXPECT_GE(found, 6);
  data::SourceFrame bad;
  bad.rgb = cv::Mat(size, CV_8UC1, cv::Scalar(0));  // not RGB: both networks refuse it
  EXPECT_THROW(concurrent.process(bad), std::invalid_argument);
  const runtime::TipResult after = concurrent.process(frames().frames.back());
  EXPECT_TRUE(after.found);
}
