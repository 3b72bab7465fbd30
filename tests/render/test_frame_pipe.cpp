// FramePipe, the video writers' encoder thread: every frame worked on, in order, from a
// copy; a worker's exception reaches the caller and stops the pipe.
#include "render/frame_pipe.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

using feri::render::FramePipe;

TEST(FramePipe, WorksOnEveryFrameInOrderFromACopy) {
  std::vector<int> seen;
  {
    FramePipe pipe([&](const cv::Mat& m) { seen.push_back(m.at<int>(0, 0)); });
    cv::Mat frame(4, 4, CV_32S);
    for (int i = 0; i < 100; ++i) {
      frame.setTo(i);  // the caller reuses its frame at once
      pipe.submit(frame);
    }
    pipe.close();
  }
  ASSERT_EQ(seen.size(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[size_t(i)], i);
}

TEST(FramePipe, AWorkersErrorIsThrownByLaterCallsAndStopsTheWork) {
  int worked = 0;
  FramePipe pipe([&](const cv::Mat& m) {
    if (m.at<int>(0, 0) == 3) throw std::runtime_error("frame 3 failed");
    ++worked;
  });
  cv::Mat frame(2, 2, CV_32S);
  bool thrown = false;
  for (int i = 0; i < 50 && !thrown; ++i) {
    frame.setTo(i);
    try {
      pipe.submit(frame);
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "frame 3 failed");
      thrown = true;
    }
  }
  EXPECT_TRUE(thrown);
  EXPECT_THROW(pipe.close(), std::runtime_error);
  EXPECT_EQ(worked, 3);  // frames 0, 1, 2; none after the failure
}

TEST(FramePipe, CloseWithoutFramesAndDestroyWithoutClose) {
  FramePipe a([](const cv::Mat&) {});
  a.close();
  int worked = 0;
  {
    FramePipe b([&](const cv::Mat&) { ++worked; });
    b.submit(cv::Mat(1, 1, CV_8U, cv::Scalar(0)));
  }  // abandoned: a frame still waiting may be dropped, and nothing hangs
  EXPECT_LE(worked, 1);
}
