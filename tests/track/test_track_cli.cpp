// `feri track`'s refusals: each bad input with its message, and no output file left behind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <bitset>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <span>
#include <string>
#include <tuple>

#include "fap/fap.h"
#include "feri/track/edge_curves.h"
#include "feri/track/encode.h"
#include "feri/track/head_pose.h"
#include "feri/track/inner_lips.h"
#include "feri/track/landmark_map.h"
#include "feri/track/neutral_frame.h"
#include "feri/track/output.h"
#include "feri/track/track.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/image_io.h"
#include "render/landmarks.h"
#include "render/mesh_template.h"
#include "render/video.h"
#include "tests/track/track_test_util.h"

namespace fs = std::filesystem;
using feri::data::Item;
using namespace track_test;

// ---------------------------------------------------------------------------------------
// Error cases: each with its message, and no output file left behind.

class TrackErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (libdlib-data)";
    dir_ = temp_dir() / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  // Runs feri track on `video`; expects failure with `message` and no file in the folder
  // other than the input.
  void expect_refused(const fs::path& video, const std::string& message) {
    const auto before = listing(dir_);
    CmdResult r = run("track " + video.string() + " -o " + (dir_ / "out.fap").string() + " --curves " +
                (dir_ / "c.json").string());
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(video.filename().string()), std::string::npos) << "the message names the file: " << r.output;
    EXPECT_EQ(listing(dir_), before) << "output left behind";
  }
  fs::path dir_;
};

TEST_F(TrackErrors, MissingFile) { expect_refused(dir_ / "nothing.mp4", "no such file"); }

TEST_F(TrackErrors, UnreadableFile) {
  std::ofstream(dir_ / "garbage.mp4") << std::string(4000, 'x') << "this is not a video";
  expect_refused(dir_ / "garbage.mp4", "cannot");
}

TEST_F(TrackErrors, AudioOnlyFile) {
  // A real WAV file: one second of a 440 Hz tone, 16-bit mono at 8 kHz.
  const fs::path p = dir_ / "tone.wav";
  std::ofstream o(p, std::ios::binary);
  const uint32_t rate = 8000, n = 8000, bytes = n * 2;
  auto u32 = [&](uint32_t v) { o.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { o.write(reinterpret_cast<const char*>(&v), 2); };
  o << "RIFF";
  u32(36 + bytes);
  o << "WAVEfmt ";
  u32(16), u16(1), u16(1), u32(rate), u32(rate * 2), u16(2), u16(16);
  o << "data";
  u32(bytes);
  for (uint32_t i = 0; i < n; ++i) u16(uint16_t(int16_t(8000 * std::sin(2 * M_PI * 440 * i / rate))));
  o.close();
  expect_refused(p, "no video stream");
}

TEST_F(TrackErrors, ZeroFrames) {
  // An MP4 file with a video stream and no frames (helper B's writer finished at once).
  const fs::path p = dir_ / "empty.mp4";
  {
    auto w = feri::render::open_video(p.string(), {64, 48}, {});
    w->finish();
  }
  ASSERT_TRUE(fs::exists(p));
  // libav refuses such a file when opening it (the container holds no decodable stream
  // parameters) or the tracker finds no frame in it: either way a clear refusal naming it.
  const auto before = listing(dir_);
  CmdResult r = run("track " + p.string() + " -o " + (dir_ / "out.fap").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.output.find("no frames") != std::string::npos || r.output.find("no video stream") != std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("empty.mp4"), std::string::npos) << r.output;
  EXPECT_EQ(listing(dir_), before);
}

TEST_F(TrackErrors, NoFace) {
  const fs::path p = dir_ / "wall.mkv";
  {
    auto w = feri::render::open_video(p.string(), {160, 120}, {});
    cv::Mat m(120, 160, CV_8UC3);
    for (int i = 0; i < 10; ++i) {
      for (int y = 0; y < m.rows; ++y) m.row(y).setTo(cv::Scalar(80 + y / 2 + i, 120, 160 - y / 3));
      w->write(m);
    }
    w->finish();
  }
  expect_refused(p, "no face found in any of the 10 frames");
}

TEST_F(TrackErrors, BadNeutralFrame) {
  auto video = feri::data::find(Item::FranckVideo);
  if (!video) GTEST_SKIP() << "franck.mp4 is absent (run scripts/setup)";
  CmdResult r = run("track " + video->string() + " --max-frames 5 --neutral-frame 9 -o " + (dir_ / "out.fap").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("neutral frame 9 is out of range"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out.fap"));
  r = run("track " + video->string() + " --neutral-frame soon -o " + (dir_ / "out.fap").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--neutral-frame"), std::string::npos) << r.output;
}
