// data::SequenceRecorder: a round trip, a writer killed with SIGKILL part-way (the file opens with
// every frame it reported), and refused frames that leave the file as it was.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>

#include "../common/run_tool.hpp"
#include "lapfov/data/sequence_recorder.hpp"
#include "sequence_fixtures.hpp"

namespace lapfov::testing {
namespace {

class SequenceRecorderTest : public DirTest {
 protected:
  SequenceRecorderTest() : DirTest("lapfov_recorder_") {}
};

void expect_same_frame(const data::Frame& a, const data::Frame& b) {
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.tip_mask, b.tip_mask, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.tool_mask, b.tool_mask, cv::NORM_INF), 0.0);
  EXPECT_EQ((a.T_base_ee - b.T_base_ee).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.timestamp_s, b.timestamp_s);
}

TEST_F(SequenceRecorderTest, ClosedRecordingIsAnOrdinarySequenceFile) {
  const data::SequenceMeta m = small_meta("rec");
  std::mt19937 rng(3);
  std::vector<data::Frame> frames;
  {
    data::SequenceRecorder rec(p("a.h5"), m);
    for (int i = 0; i < 7; ++i) {
      frames.push_back(make_frame(i, m.height, m.width, rng));
      rec.append(frames.back());
      EXPECT_EQ(rec.frames_written(), i + 1);
    }
    rec.close();
  }
  const data::SequenceFile f(p("a.h5"));
  const data::SequenceMeta& r = f.meta("rec");
  EXPECT_FALSE(r.recovered);
  EXPECT_EQ(r.num_frames, 7);  // the announced 4 are ignored: a recording has its own length
  EXPECT_EQ((r.K - m.K).norm(), 0.0);
  EXPECT_EQ((r.T_ee_cam - m.T_ee_cam).norm(), 0.0);
  EXPECT_EQ(r.dist, m.dist);
  EXPECT_TRUE(r.has_depth && r.has_tip_mask && r.has_tool_mask);
  for (int i = 0; i < 7; ++i) expect_same_frame(f.read_frame("rec", i), frames[i]);
}

TEST_F(SequenceRecorderTest, KilledRecordingKeepsEveryFrameItReported) {
  const data::SequenceMeta m = small_meta("rec");
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // the writer: reports each frame once append() has returned
    ::close(fds[0]);
    std::mt19937 rng(3);
    data::SequenceRecorder rec(p("k.h5"), m);
    for (int i = 0;; ++i) {
      rec.append(make_frame(i, m.height, m.width, rng));
      const int n = rec.frames_written();
      if (::write(fds[1], &n, sizeof n) != sizeof n) ::_exit(3);
    }
  }
  ::close(fds[1]);
  int reported = 0, n = 0;
  while (reported < 40 && ::read(fds[0], &n, sizeof n) == sizeof n) reported = n;
  ::kill(child, SIGKILL);  // somewhere inside the next append
  int status = 0;
  ::waitpid(child, &status, 0);
  ::close(fds[0]);
  ASSERT_TRUE(WIFSIGNALED(status));
  ASSERT_EQ(reported, 40);

  const data::SequenceFile f(p("k.h5"));
  const data::SequenceMeta& r = f.meta("rec");
  EXPECT_TRUE(r.recovered);
  EXPECT_GE(r.num_frames, reported);
  std::mt19937 rng(3);  // the same frames again
  for (int i = 0; i < r.num_frames; ++i)
    expect_same_frame(f.read_frame("rec", i), make_frame(i, m.height, m.width, rng));
}

TEST_F(SequenceRecorderTest, RefusedFramesNameTheFieldAndLeaveTheFileAsItWas) {
  const data::SequenceMeta m = small_meta("rec");
  std::mt19937 rng(3);
  data::SequenceRecorder rec(p("b.h5"), m);
  data::Frame good = make_frame(0, m.height, m.width, rng);
  rec.append(good);
  auto refused = [&](data::Frame f, const std::string& field) {
    try {
      rec.append(f);
      ADD_FAILURE() << "accepted a bad " << field;
    } catch (const data::DataError& e) {
      EXPECT_NE(std::string(e.what()).find("/sequences/rec/" + field), std::string::npos)
          << e.what();
    }
    EXPECT_EQ(rec.frames_written(), 1);
  };
  data::Frame f = make_frame(1, m.height, m.width, rng);
  data::Frame bad = f;
  bad.image = cv::Mat::zeros(m.height + 1, m.width, CV_8UC3);
  refused(bad, "images");
  bad = f;
  bad.depth.release();
  refused(bad, "depth");
  bad = f;
  bad.T_base_ee(0, 0) = NAN;
  refused(bad, "T_base_ee");
  bad = f;
  bad.timestamp_s = good.timestamp_s;  // not after the previous frame
  refused(bad, "timestamps");
  rec.append(f);
  rec.close();
  EXPECT_EQ(data::SequenceFile(p("b.h5")).meta("rec").num_frames, 2);

  data::SequenceMeta no_name = m;
  no_name.name = "a/b";
  EXPECT_THROW(data::SequenceRecorder(p("c.h5"), no_name), data::DataError);
  EXPECT_THROW(data::SequenceRecorder((dir_ / "missing" / "d.h5").string(), m), data::DataError);
}

TEST_F(SequenceRecorderTest, AnInterruptedRecordingWithoutFramesIsRefusedClearly) {
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    data::SequenceRecorder rec(p("e.h5"), small_meta("rec"));
    ::raise(SIGKILL);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  try {
    data::SequenceFile f(p("e.h5"));
    ADD_FAILURE() << "opened";
  } catch (const data::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("no complete frame"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lapfov::testing
