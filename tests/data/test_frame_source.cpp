// Frame sources on small files written here: an MJPG video, a PNG folder and an HDF5 sequence
// file, each read back through the one interface; bad input fails with a DataError naming it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/run_tool.hpp"
#include "data/sequence_fixtures.hpp"
#include "lapfov/data/frame_source.hpp"

namespace fs = std::filesystem;
namespace data = lapfov::data;

namespace {

constexpr int kVideoFrames = 10;
constexpr double kVideoFps = 20.0;
const cv::Size kVideoSize(64, 48);

// Smooth content (JPEG keeps it within a few grey levels) that differs from frame to frame.
cv::Mat video_frame_bgr(int i) {
  cv::Mat bgr(kVideoSize, CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      bgr.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(20 + 20 * i), static_cast<uchar>(60 + 2 * x),
                    static_cast<uchar>(200 - 15 * i));
  return bgr;
}

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total() * a.channels());
}

// The message of the DataError that `f` throws ("" when it throws none).
template <class F>
std::string data_error(F&& f) {
  try {
    f();
  } catch (const data::DataError& e) {
    return e.what();
  }
  return "";
}

class FrameSource : public lapfov::testing::DirTest {
 protected:
  FrameSource() : DirTest("lapfov_fs_") {}

  std::string write_video() const {
    const std::string path = p("clip.avi");
    {
      cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kVideoFps, kVideoSize);
      EXPECT_TRUE(w.isOpened());
      for (int i = 0; i < kVideoFrames; ++i) w.write(video_frame_bgr(i));
    }
    cv::VideoCapture check(path, cv::CAP_FFMPEG);
    EXPECT_TRUE(check.isOpened()) << path << " does not reopen";
    return path;
  }

  // Frames of distinct colours; frame 1 has B=10, G=20, R=30 everywhere.
  std::vector<cv::Mat> write_folder(const std::string& name, int n) const {
    fs::create_directories(dir_ / name);
    std::mt19937 rng(3);
    std::vector<cv::Mat> bgr;
    for (int i = 0; i < n; ++i) {
      cv::Mat im(6, 8, CV_8UC3);
      if (i == 1) {
        im.setTo(cv::Scalar(10, 20, 30));
      } else {
        cv::randu(im, 0, 256);
      }
      cv::imwrite((dir_ / name / ("f" + std::to_string(i) + ".png")).string(), im);
      bgr.push_back(im);
    }
    return bgr;
  }

  // Two sequences "a" and "b" (4 frames each, 8x6) stamped at 25 Hz from t0 = 1 s; `truth`:
  // with depth and tip masks.
  std::string write_h5(const std::string& name, std::vector<data::Frame>* frames,
                       bool truth = true) const {
    const std::string path = p(name);
    std::mt19937 rng(7);
    data::SequenceWriter w(path);
    for (const char* seq : {"a", "b"}) {
      data::SequenceMeta m = lapfov::testing::small_meta(seq);
      m.has_depth = m.has_tip_mask = truth;
      w.begin_sequence(m);
      for (int i = 0; i < m.num_frames; ++i) {
        data::Frame f = lapfov::testing::make_frame(i, m.height, m.width, rng);
        f.timestamp_s = 1.0 + i / 25.0;
        if (!truth) f.depth = f.tip_mask = cv::Mat();
        if (frames) frames->push_back(f);
        w.append(f);
      }
      w.end_sequence();
    }
    w.close();
    return path;
  }
};

}  // namespace

TEST_F(FrameSource, VideoFramesWithinJpegToleranceAndExactCount) {
  const std::string path = write_video();
  auto src = data::open_video(path, /*count_frames=*/true);
  EXPECT_EQ(src->frame_count(), kVideoFrames);
  EXPECT_EQ(src->frame_size(), kVideoSize);
  EXPECT_DOUBLE_EQ(src->nominal_rate_hz(), kVideoFps);
  EXPECT_TRUE(src->recorded());
  EXPECT_EQ(src->describe(), path);
  data::SourceFrame f;
  for (int i = 0; i < kVideoFrames; ++i) {
    ASSERT_TRUE(src->grab({}, f)) << "frame " << i;
    ASSERT_EQ(f.rgb.type(), CV_8UC3);
    cv::Mat rgb;
    cv::cvtColor(video_frame_bgr(i), rgb, cv::COLOR_BGR2RGB);
    EXPECT_LT(mean_abs_diff(f.rgb, rgb), 4.0) << "frame " << i;
    EXPECT_EQ(f.index, i);
    EXPECT_EQ(f.segment, 0);
    EXPECT_DOUBLE_EQ(f.stamp_s, i / kVideoFps);
    EXPECT_FALSE(f.has_pose);
    EXPECT_TRUE(f.gt_depth.empty());
  }
  EXPECT_FALSE(src->grab({}, f));
  // Without counting: the container's estimate (an AVI index is exact).
  EXPECT_EQ(data::open_video(path)->frame_count(), kVideoFrames);
}

TEST_F(FrameSource, VideoSkipThenGrabLandsOnTheRightIndex) {
  auto src = data::open_video(write_video());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(src->skip());  // the first skip drops the probed frame
  data::SourceFrame f;
  ASSERT_TRUE(src->grab({}, f));
  EXPECT_EQ(f.index, 3);
  EXPECT_DOUBLE_EQ(f.stamp_s, 3 / kVideoFps);
  cv::Mat rgb;
  cv::cvtColor(video_frame_bgr(3), rgb, cv::COLOR_BGR2RGB);
  EXPECT_LT(mean_abs_diff(f.rgb, rgb), 4.0);
  for (int i = 4; i < kVideoFrames; ++i) EXPECT_TRUE(src->skip());
  EXPECT_FALSE(src->skip());
  EXPECT_FALSE(src->grab({}, f));
}

TEST_F(FrameSource, FolderExactPixelsInRgbOrder) {
  const std::vector<cv::Mat> bgr = write_folder("frames", 4);
  auto src = data::open_image_folder(p("frames"), 5.0);
  EXPECT_EQ(src->frame_count(), 4);
  EXPECT_EQ(src->frame_size(), cv::Size(8, 6));
  EXPECT_DOUBLE_EQ(src->nominal_rate_hz(), 5.0);
  data::SourceFrame f;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(src->grab({}, f));
    cv::Mat rgb;
    cv::cvtColor(bgr[i], rgb, cv::COLOR_BGR2RGB);
    EXPECT_EQ(cv::norm(f.rgb, rgb, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(f.index, i);
    EXPECT_DOUBLE_EQ(f.stamp_s, i / 5.0);
    if (i == 1) {
      EXPECT_EQ(f.rgb.at<cv::Vec3b>(2, 3), cv::Vec3b(30, 20, 10));  // R, G, B
    }
  }
  EXPECT_FALSE(src->grab({}, f));

  auto again = data::open_image_folder(p("frames"), 5.0);
  ASSERT_TRUE(again->skip());
  ASSERT_TRUE(again->skip());
  ASSERT_TRUE(again->grab({}, f));
  EXPECT_EQ(f.index, 2);
  cv::Mat rgb;
  cv::cvtColor(bgr[2], rgb, cv::COLOR_BGR2RGB);
  EXPECT_EQ(cv::norm(f.rgb, rgb, cv::NORM_INF), 0.0);
  ASSERT_TRUE(again->skip());
  EXPECT_FALSE(again->skip());
}

TEST_F(FrameSource, FolderRefusesAnImageOfAnotherSizeOrOneThatDoesNotDecode) {
  write_folder("mixed", 2);
  cv::imwrite(p("mixed/f2.png"), cv::Mat(7, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  auto src = data::open_image_folder(p("mixed"));
  data::SourceFrame f;
  ASSERT_TRUE(src->grab({}, f));
  ASSERT_TRUE(src->grab({}, f));
  const std::string err = data_error([&] { src->grab({}, f); });
  EXPECT_NE(err.find(p("mixed/f2.png") + ": image is 8x7, the first"), std::string::npos) << err;

  write_folder("junk", 1);
  std::ofstream(p("junk/f1.png")) << "not a png";
  auto junk = data::open_image_folder(p("junk"));
  ASSERT_TRUE(junk->grab({}, f));
  const std::string bad = data_error([&] { junk->grab({}, f); });
  EXPECT_NE(bad.find(p("junk/f1.png") + ": cannot decode image"), std::string::npos) << bad;

  fs::create_directories(dir_ / "empty");
  const std::string none = data_error([&] { data::open_image_folder(p("empty")); });
  EXPECT_NE(none.find(p("empty") + ": no images found"), std::string::npos) << none;
  EXPECT_THROW(data::open_image_folder(p("mixed"), 0.0), std::invalid_argument);
}

TEST_F(FrameSource, Hdf5PosesStampsTruthAndSegments) {
  std::vector<data::Frame> frames;
  const std::string path = write_h5("seqs.h5", &frames);
  data::Hdf5SourceOptions opt;
  opt.depth = opt.tip_mask = true;
  auto src = data::open_hdf5_frames(path, opt);
  EXPECT_EQ(src->frame_count(), 8);
  EXPECT_EQ(src->frame_size(), cv::Size(8, 6));
  EXPECT_NEAR(src->nominal_rate_hz(), 25.0, 1e-9);
  EXPECT_EQ(src->describe(), path);
  data::SourceFrame f;
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(src->grab({}, f)) << k;
    const data::Frame& g = frames[k];
    EXPECT_EQ(f.index, k);
    EXPECT_EQ(f.segment, k / 4);
    EXPECT_EQ(cv::norm(f.rgb, g.image, cv::NORM_INF), 0.0);
    EXPECT_TRUE(f.has_pose);
    EXPECT_EQ(f.T_base_ee, g.T_base_ee);
    EXPECT_EQ(f.stamp_s, g.timestamp_s);
    ASSERT_EQ(f.gt_depth.type(), CV_32FC1);
    EXPECT_EQ(cv::norm(f.gt_depth, g.depth, cv::NORM_INF), 0.0);
    ASSERT_EQ(f.gt_tip_mask.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(f.gt_tip_mask, g.tip_mask, cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(src->grab({}, f));

  // Ground truth only on request; the requested sequences in the requested order; skip().
  data::Hdf5SourceOptions ba;
  ba.sequences = {"b", "a"};
  auto rev = data::open_hdf5_frames(path, ba);
  ASSERT_TRUE(rev->grab({}, f));
  EXPECT_EQ(cv::norm(f.rgb, frames[4].image, cv::NORM_INF), 0.0);
  EXPECT_EQ(f.segment, 0);
  EXPECT_TRUE(f.gt_depth.empty());
  EXPECT_TRUE(f.gt_tip_mask.empty());
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(rev->skip());
  ASSERT_TRUE(rev->grab({}, f));
  EXPECT_EQ(f.index, 5);
  EXPECT_EQ(f.segment, 1);
  EXPECT_EQ(cv::norm(f.rgb, frames[1].image, cv::NORM_INF), 0.0);  // a's second frame
  EXPECT_EQ(f.T_base_ee, frames[1].T_base_ee);

  data::Hdf5SourceOptions unknown;
  unknown.sequences = {"zz"};
  const std::string err = data_error([&] { data::open_hdf5_frames(path, unknown); });
  EXPECT_NE(err.find(path + ": /sequences/zz"), std::string::npos) << err;
}

TEST_F(FrameSource, Hdf5RefusesRequestedGroundTruthTheFileLacks) {
  const std::string path = write_h5("plain.h5", nullptr, /*truth=*/false);
  data::SourceFrame f;
  EXPECT_TRUE(data::open_hdf5_frames(path)->grab({}, f));
  data::Hdf5SourceOptions opt;
  opt.depth = true;
  const std::string depth = data_error([&] { data::open_hdf5_frames(path, opt); });
  EXPECT_NE(depth.find(path + ": /sequences/a/depth"), std::string::npos) << depth;
  opt.depth = false;
  opt.tip_mask = true;
  const std::string tip = data_error([&] { data::open_hdf5_frames(path, opt); });
  EXPECT_NE(tip.find(path + ": /sequences/a/tip_mask"), std::string::npos) << tip;
}

TEST_F(FrameSource, BadInputIsADataErrorNamingThePath) {
  const std::string missing = p("missing.mp4");
  for (const auto& open : std::vector<std::function<void()>>{
           [&] { data::open_video(missing); }, [&] { data::open_image_folder(missing); },
           [&] { data::open_hdf5_frames(missing); }, [&] { data::open_recording(missing); }}) {
    const std::string err = data_error(open);
    EXPECT_EQ(err, missing + ": no such file or folder");
  }
  // A corrupt video: our one line, and nothing from the decoder on stderr.
  std::ofstream(p("corrupt.mp4")) << "this is not a video, just some bytes";
  ::testing::internal::CaptureStderr();
  const std::string video = data_error([&] { data::open_recording(p("corrupt.mp4")); });
  const std::string chatter = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(video, p("corrupt.mp4") + ": cannot read a frame (not a video?)");
  EXPECT_EQ(chatter, "");
  // A truncated HDF5 file, and a file named .h5 that is not HDF5 at all.
  const std::string good = write_h5("good.h5", nullptr);
  {
    std::ifstream in(good, std::ios::binary);
    std::string head(600, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    std::ofstream(p("truncated.h5"), std::ios::binary) << head;
  }
  EXPECT_TRUE(data::is_hdf5_file(p("truncated.h5")));
  const std::string trunc = data_error([&] { data::open_recording(p("truncated.h5")); });
  EXPECT_EQ(trunc.rfind(p("truncated.h5") + ": ", 0), 0u) << trunc;
  std::ofstream(p("text.h5")) << "plain text";
  EXPECT_FALSE(data::is_hdf5_file(p("text.h5")));
  const std::string text = data_error([&] { data::open_recording(p("text.h5")); });
  EXPECT_NE(text.find(p("text.h5") + ": not an HDF5 file"), std::string::npos) << text;
}

TEST_F(FrameSource, OpenRecordingPicksTheKind) {
  write_folder("frames", 3);
  const std::string video = write_video();
  const std::string h5 = write_h5("seqs.h5", nullptr);
  fs::copy_file(h5, p("seqs.dat"));  // HDF5 by its signature, whatever the name
  data::RecordingOptions opt;
  opt.folder_rate_hz = 7.0;
  opt.count_video_frames = true;
  data::SourceFrame f;

  auto folder = data::open_recording(p("frames"), opt);
  EXPECT_DOUBLE_EQ(folder->nominal_rate_hz(), 7.0);
  EXPECT_EQ(folder->frame_count(), 3);

  auto vid = data::open_recording(video, opt);
  EXPECT_DOUBLE_EQ(vid->nominal_rate_hz(), kVideoFps);
  EXPECT_EQ(vid->frame_count(), kVideoFrames);
  ASSERT_TRUE(vid->grab({}, f));
  EXPECT_FALSE(f.has_pose);

  for (const std::string& path : {h5, p("seqs.dat")}) {
    auto seq = data::open_recording(path, opt);
    EXPECT_EQ(seq->frame_count(), 8) << path;
    ASSERT_TRUE(seq->grab({}, f));
    EXPECT_TRUE(f.has_pose) << path;
    EXPECT_TRUE(f.gt_depth.empty());
  }
  opt.hdf5.depth = true;
  ASSERT_TRUE(data::open_recording(h5, opt)->grab({}, f));
  EXPECT_FALSE(f.gt_depth.empty());
}

// A source that implements only grab(): skip() falls back to grabbing and dropping a frame.
TEST(FrameSourceDefault, SkipGrabsAndDrops) {
  struct Counter final : data::FrameSource {
    long next = 0;
    bool grab(const data::FrameRequest&, data::SourceFrame& out) override {
      if (next >= 3) return false;
      out.index = next++;
      return true;
    }
    double nominal_rate_hz() const override { return 1.0; }
    long frame_count() const override { return 3; }
    cv::Size frame_size() const override { return {1, 1}; }
    bool recorded() const override { return false; }
    std::string describe() const override { return "counter"; }
  } src;
  data::SourceFrame f;
  EXPECT_TRUE(src.skip());
  EXPECT_TRUE(src.grab({}, f));
  EXPECT_EQ(f.index, 1);
  EXPECT_TRUE(src.skip());
  EXPECT_FALSE(src.skip());
}

// A live camera on GStreamer's test source (gstreamer1.0-plugins-base): frames stamped on the
// host monotonic clock as they are captured, the latest-frame policy's drops counted exactly
// (an index jump of k is k - 1 drops), the end of the stream reported as a failed grab.
namespace {

const char* kTestPipeline =
    "videotestsrc is-live=true pattern=ball ! video/x-raw,width=160,height=120,framerate=30/1 ! "
    "videoconvert ! video/x-raw,format=BGR ! appsink";

std::unique_ptr<data::LiveCamera> open_test_camera(const std::string& pipeline,
                                                   const data::CameraOptions& opt,
                                                   std::string* why) {
  try {
    return data::open_camera(pipeline, opt);
  } catch (const data::DataError& e) {
    *why = e.what();
    return nullptr;
  }
}

double now_monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

TEST(LiveCamera, GStreamerTestPipelineStampsAndCountsDrops) {
  std::string why;
  const double t_open = now_monotonic_s();
  auto cam = open_test_camera(kTestPipeline, {}, &why);
  if (!cam)
    GTEST_SKIP() << "no GStreamer test pipeline here (needs OpenCV with GStreamer and "
                    "gstreamer1.0-plugins-base): "
                 << why;
  EXPECT_FALSE(cam->recorded());
  EXPECT_EQ(cam->frame_count(), -1);
  EXPECT_EQ(cam->frame_size(), cv::Size(160, 120));
  EXPECT_NEAR(cam->nominal_rate_hz(), 30.0, 1e-9);
  data::SourceFrame f;
  long last_index = -1;
  double last_stamp = t_open;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(cam->grab({}, f)) << cam->stats().last_error;
    EXPECT_EQ(f.rgb.type(), CV_8UC3);
    EXPECT_EQ(f.rgb.size(), cv::Size(160, 120));
    EXPECT_GT(f.index, last_index);
    EXPECT_GT(f.stamp_s, last_stamp);         // stamped at capture, after the last one
    EXPECT_LE(f.stamp_s, now_monotonic_s());  // and before we got it
    last_index = f.index;
    last_stamp = f.stamp_s;
  }
  // Not grabbing while the camera runs: the frames in between are dropped, and counted.
  const auto before = cam->stats();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(cam->grab({}, f)) << cam->stats().last_error;
  const auto after = cam->stats();
  EXPECT_GT(f.index - last_index, 1);
  EXPECT_EQ(after.dropped - before.dropped, f.index - last_index - 1);
  EXPECT_EQ(after.delivered, 9);
  EXPECT_EQ(after.errors, 0);
  EXPECT_TRUE(after.connected);
  EXPECT_EQ(after.captured, f.index + 1);
}

TEST(LiveCamera, EndOfStreamIsAFailedGrabWithTheReason) {
  data::CameraOptions opt;
  opt.reconnect_interval_s = 0;  // stays disconnected
  std::string why;
  auto cam = open_test_camera(
      "videotestsrc is-live=true num-buffers=5 ! video/x-raw,width=64,height=48,framerate=30/1 ! "
      "videoconvert ! video/x-raw,format=BGR ! appsink",
      opt, &why);
  if (!cam) GTEST_SKIP() << "no GStreamer test pipeline here: " << why;
  data::SourceFrame f;
  int ok = 0;
  while (cam->grab({}, f)) ASSERT_LT(++ok, 6);
  const auto st = cam->stats();
  EXPECT_FALSE(st.connected);
  EXPECT_EQ(st.errors, 1);
  EXPECT_NE(st.last_error.find("disconnected"), std::string::npos) << st.last_error;
  EXPECT_FALSE(cam->grab({}, f));  // and again, at once
  EXPECT_EQ(cam->stats().errors, 2);
}

TEST(LiveCamera, BadDeviceOrPipelineIsADataError) {
  for (const std::string spec : {"/dev/video_lapfov_none", "97", "no_such_gst_element ! appsink"}) {
    try {
      data::open_camera(spec);
      ADD_FAILURE() << "opened " << spec;
    } catch (const data::DataError& e) {
      EXPECT_NE(std::string(e.what()).find("camera " + spec), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(data::open_camera(""), data::DataError);
}
