// `feri render` end to end: real libav files decoded back, atomic output, errors.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

#include "fap/fap.h"
#include "render/image_io.h"
#include "render/data_paths.h"
#include "render/video.h"

namespace fs = std::filesystem;
using feri::render::VideoReader;

namespace {

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("feri-render-" + std::to_string(getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  int feri(const std::string& args) {
    std::string cmd = std::string(FERI_BIN) + " " + args + " -q 2>" + path("stderr.txt");
    int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string err() const {
    std::ifstream f(dir_ / "stderr.txt");
    return std::string(std::istreambuf_iterator<char>(f), {});
  }
  // Files left in the folder other than the ones the test made.
  std::vector<std::string> leftovers() const {
    std::vector<std::string> out;
    for (auto& e : fs::directory_iterator(dir_)) {
      std::string n = e.path().filename().string();
      if (n != "stderr.txt" && n.rfind("in", 0) != 0) out.push_back(n);
    }
    return out;
  }
  void write_fap(const std::string& name, int frames, const std::string& rate, int jaw_every = 0) {
    fap::Stream s;
    s.header.name = "test";
    s.header.rate = fap::parse_rate(rate);
    s.header.declared = frames;
    for (int i = 0; i < frames; ++i) {
      fap::Frame f;
      f.set(3, jaw_every ? double((i % jaw_every) * 40) : 0.0);
      f.set(31, 0);
      s.frames.push_back(f);
    }
    std::ofstream(path(name)) << fap::write_string(s);
  }
  fs::path dir_;
};

std::string q(const std::string& s) { return "'" + s + "'"; }

}  // namespace

TEST_F(RenderCli, AllFapsZeroRendersThePhotoExactlyInFfv1) {
  write_fap("in.fap", 5, "25");
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " -o " + q(path("out.mkv"))), 0) << err();
  cv::Mat photo = feri::render::read_image_bgr8(feri::data::require(feri::data::Item::DefaultFace));
  VideoReader r(path("out.mkv"));
  cv::Mat f;
  int n = 0;
  while (r.read(f)) {
    ASSERT_EQ(f.size(), photo.size());
    EXPECT_EQ(cv::norm(f, photo, cv::NORM_INF), 0.0) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST_F(RenderCli, Mp4HasTheFapFilesFramesRateAndSize) {
  write_fap("in.fap", 30, "29.97", 10);
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " -o " + q(path("out.mp4")) + " --preset ultrafast"), 0) << err();
  VideoReader r(path("out.mp4"));
  EXPECT_EQ(r.rate(), (fap::Rational{30000, 1001}));
  EXPECT_EQ(r.codec(), "h264");
  cv::Mat f;
  int n = 0;
  while (r.read(f)) ++n;
  EXPECT_EQ(n, 30);
  EXPECT_EQ(r.size(), cv::Size(512, 600));
  EXPECT_TRUE(leftovers() == std::vector<std::string>{"out.mp4"});
}

TEST_F(RenderCli, PngSequenceAndSizeAndCrop) {
  write_fap("in.fap", 3, "25", 2);
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " -o " + q(path("f.png")) + " --crop face --size 200x240"), 0) << err();
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "f_%06d.png", i);
    cv::Mat img = feri::render::read_image_bgr8(path(name));
    EXPECT_EQ(img.size(), cv::Size(200, 240)) << name;
  }
}

TEST_F(RenderCli, SeveralFacesSideBySide) {
  write_fap("in.fap", 2, "25", 1);
  // The default face twice: the same FAP series on both, in sync.
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " -o " + q(path("out.mkv"))), 0) << err();
  const fs::path cached = feri::data::cache_dir() / "default-face.json";
  ASSERT_TRUE(fs::exists(cached));
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " --face " + q(cached.string()) + " --face " + q(cached.string()) +
                 " -o " + q(path("two.mkv"))),
            0)
      << err();
  VideoReader one(path("out.mkv")), two(path("two.mkv"));
  EXPECT_EQ(two.size(), cv::Size(1024, 600));
  cv::Mat a, b;
  ASSERT_TRUE(one.read(a) && two.read(b));
  EXPECT_EQ(cv::norm(b(cv::Rect(0, 0, 512, 600)), a, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(b(cv::Rect(512, 0, 512, 600)), a, cv::NORM_INF), 0.0);
}

TEST_F(RenderCli, AudioTrackIsMuxed) {
  // One second of a 440 Hz tone as a 16-bit mono WAV, written here.
  const int rate = 16000;
  std::vector<int16_t> pcm(rate);
  for (int i = 0; i < rate; ++i) pcm[size_t(i)] = int16_t(8000 * std::sin(2 * M_PI * 440 * i / rate));
  {
    std::ofstream w(path("in.wav"), std::ios::binary);
    auto u32 = [&](uint32_t v) { w.write(reinterpret_cast<const char*>(&v), 4); };
    auto u16 = [&](uint16_t v) { w.write(reinterpret_cast<const char*>(&v), 2); };
    w << "RIFF";
    u32(36 + rate * 2);
    w << "WAVEfmt ";
    u32(16), u16(1), u16(1), u32(rate), u32(rate * 2), u16(2), u16(16);
    w << "data";
    u32(rate * 2);
    w.write(reinterpret_cast<const char*>(pcm.data()), std::streamsize(pcm.size() * 2));
  }
  write_fap("in.fap", 25, "25", 5);
  ASSERT_EQ(feri("render " + q(path("in.fap")) + " -o " + q(path("out.mp4")) + " --preset ultrafast --audio " +
                 q(path("in.wav"))),
            0)
      << err();
  VideoReader r(path("out.mp4"));
  ASSERT_TRUE(r.audio().present);
  EXPECT_EQ(r.audio().codec, "aac");
  EXPECT_NEAR(r.audio().duration, 1.0, 0.05);
}

TEST_F(RenderCli, ErrorsLeaveNoOutput) {
  write_fap("in.fap", 5, "25");
  EXPECT_NE(feri("render " + q(path("in.fap")) + " -o /nonexistent-folder/out.mp4"), 0);
  EXPECT_NE(err().find("/nonexistent-folder"), std::string::npos) << err();
  EXPECT_NE(feri("render " + q(path("in.fap")) + " -o " + q(path("out.mp4")) + " --preset no-such-preset"), 0);
  EXPECT_TRUE(leftovers().empty());
  std::ofstream(path("in-bad.fap")) << "2.1 bad 25 1\n0 0 2\n";
  EXPECT_EQ(feri("render " + q(path("in-bad.fap")) + " -o " + q(path("out.mp4"))), 1);
  EXPECT_NE(err().find("in-bad.fap:2"), std::string::npos) << err();
  EXPECT_TRUE(leftovers().empty());
  EXPECT_NE(feri("render " + q(path("in.fap")) + " --face " + q(path("in-missing.json")) + " -o " + q(path("out.mp4"))), 0);
  EXPECT_NE(err().find("in-missing.json"), std::string::npos) << err();
  EXPECT_TRUE(leftovers().empty());
}

TEST_F(RenderCli, KillDuringRenderingLeavesNoOutput) {
  write_fap("in.fap", 3000, "25", 7);
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::string out = path("out.mkv"), in = path("in.fap");
    execl(FERI_BIN, FERI_BIN, "render", in.c_str(), "-o", out.c_str(), "-q", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until the render has its (unnamed) output file open in the folder, then interrupt.
  auto writing = [&] {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec))
      if (fs::read_symlink(e.path(), ec).string().rfind(dir_.string(), 0) == 0) return true;
    return false;
  };
  for (int i = 0; i < 400 && !writing(); ++i) usleep(50000);
  ASSERT_TRUE(writing()) << "rendering never started";
  usleep(300000);
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) || WEXITSTATUS(status) != 0);
  EXPECT_TRUE(leftovers().empty()) << leftovers().front();
}
