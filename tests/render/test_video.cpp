#include "render/data_paths.h"
#include "render/video.h"

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

namespace fs = std::filesystem;
using feri::render::open_video;
using feri::render::VideoError;
using feri::render::VideoOptions;
using feri::render::VideoReader;

namespace {

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("feri-test-video-" + std::to_string(getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  size_t count() const { return size_t(std::distance(fs::directory_iterator(path_), fs::directory_iterator())); }

 private:
  fs::path path_;
};

cv::Mat photo() {
  static cv::Mat img = cv::imread(feri::data::require(feri::data::Item::DefaultFace).string(), cv::IMREAD_COLOR);
  return img;
}

// Distinct frames: the photo shifted a little each frame, with some noise (FFV1 must keep it).
std::vector<cv::Mat> frames(int n, cv::Size size, unsigned seed = 1) {
  cv::Mat base;
  cv::resize(photo(), base, size, 0, 0, cv::INTER_AREA);
  std::vector<cv::Mat> out;
  cv::RNG rng(seed);
  for (int i = 0; i < n; ++i) {
    cv::Mat A = (cv::Mat_<double>(2, 3) << 1, 0, i * 0.7, 0, 1, -i * 0.3), f, noise(size, CV_8UC3);
    cv::warpAffine(base, f, A, size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 6);
    out.push_back(f + noise);
  }
  return out;
}

// A 16-bit PCM WAV file with a sine tone, written by hand.
void write_wav(const std::string& path, double seconds, int rate = 44100, int channels = 2) {
  const uint32_t n = uint32_t(std::lround(seconds * rate));
  std::vector<int16_t> pcm(size_t(n) * channels);
  for (uint32_t i = 0; i < n; ++i)
    for (int c = 0; c < channels; ++c)
      pcm[size_t(i) * channels + c] = int16_t(8000 * std::sin(2 * M_PI * (440.0 + 110 * c) * i / rate));
  std::ofstream f(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
  const uint32_t bytes = uint32_t(pcm.size() * 2);
  f.write("RIFF", 4), u32(36 + bytes), f.write("WAVE", 4);
  f.write("fmt ", 4), u32(16), u16(1), u16(uint16_t(channels)), u32(uint32_t(rate)),
      u32(uint32_t(rate * channels * 2)), u16(uint16_t(channels * 2)), u16(16);
  f.write("data", 4), u32(bytes);
  f.write(reinterpret_cast<const char*>(pcm.data()), bytes);
}

double psnr(const cv::Mat& a, const cv::Mat& b) { return cv::PSNR(a, b); }

}  // namespace

TEST(Video, KindsByExtension) {
  EXPECT_STREQ(feri::render::video_kind("a.mp4").name, "h264");
  EXPECT_STREQ(feri::render::video_kind("a.MKV").name, "ffv1");
  EXPECT_STREQ(feri::render::video_kind("a/b_%04d.png").name, "png");
  EXPECT_STREQ(feri::render::video_kind("x.exr").name, "exr");
  EXPECT_STREQ(feri::render::video_kind("x.bin", "ffv1").name, "ffv1");
  EXPECT_THROW(feri::render::video_kind("x.avi"), VideoError);
  EXPECT_THROW(feri::render::video_kind("x.mp4", "vp9"), VideoError);
}

// Frame sequences are the image kinds; they carry no sound (nor does y4m, a single file).
TEST(Video, FrameSequencesAreTheImageKindsAndCarryNoSound) {
  for (const auto& k : feri::render::video_kinds()) {
    SCOPED_TRACE(k.name);
    if (k.sequence) EXPECT_FALSE(k.audio);
    EXPECT_EQ(k.sequence, std::string(k.name) == "png" || std::string(k.name) == "exr");
  }
}

TEST(Video, Ffv1RoundTripIsBitExact) {
  TempDir dir;
  for (cv::Size size : {cv::Size(512, 600), cv::Size(333, 201)}) {
    const std::string path = dir / ("out" + std::to_string(size.width) + ".mkv");
    auto in = frames(12, size);
    VideoOptions o;
    o.rate = {30000, 1001};
    auto w = open_video(path, size, o);
    for (const auto& f : in) w->write(f);
    w->finish();
    EXPECT_EQ(w->frames(), 12);

    VideoReader r(path);
    EXPECT_EQ(r.codec(), "ffv1");
    EXPECT_EQ(r.pixel_format(), "bgr0");
    EXPECT_EQ(r.size(), size);
    EXPECT_EQ(r.rate(), (fap::Rational{30000, 1001}));
    cv::Mat f;
    int n = 0;
    while (r.read(f)) {
      ASSERT_LT(n, 12);
      EXPECT_EQ(cv::norm(f, in[n], cv::NORM_INF), 0) << "frame " << n;
      ++n;
    }
    EXPECT_EQ(n, 12);
  }
}

TEST(Video, Mp4RoundTripFrameCountRateSize) {
  TempDir dir;
  for (fap::Rational rate : {fap::Rational{25, 1}, fap::Rational{30000, 1001}}) {
    const std::string path = dir / ("out" + std::to_string(rate.num) + ".mp4");
    auto in = frames(40, {512, 600});
    VideoOptions o;
    o.rate = rate;
    o.preset = "veryfast";
    auto w = open_video(path, {512, 600}, o);
    for (const auto& f : in) w->write(f);
    w->finish();
    EXPECT_EQ(w->coded_size(), cv::Size(512, 600));

    VideoReader r(path);
    EXPECT_EQ(r.codec(), "h264");
    EXPECT_EQ(r.pixel_format(), "yuv420p");
    EXPECT_EQ(r.size(), cv::Size(512, 600));
    EXPECT_EQ(r.rate(), rate);
    EXPECT_EQ(r.frame_count(), 40);
    EXPECT_NEAR(r.duration(), 40.0 * double(rate.den) / double(rate.num), 1e-3);
    EXPECT_FALSE(r.audio().present);
    cv::Mat f;
    int n = 0;
    double worst = 1e9;
    while (r.read(f)) {
      if (n < 40) worst = std::min(worst, psnr(f, in[n]));
      ++n;
    }
    EXPECT_EQ(n, 40);
    EXPECT_GT(worst, 30.0);  // crf 18 on a noisy photo
  }
}

TEST(Video, Mp4OddSizeIsPaddedToEven) {
  TempDir dir;
  const std::string path = dir / "odd.mp4";
  cv::Size size(301, 199);
  auto in = frames(5, size);
  VideoOptions o;
  o.preset = "ultrafast";
  auto w = open_video(path, size, o);
  EXPECT_EQ(w->coded_size(), cv::Size(302, 200));
  for (const auto& f : in) w->write(f);
  w->finish();
  VideoReader r(path);
  EXPECT_EQ(r.size(), cv::Size(302, 200));
  cv::Mat f;
  ASSERT_TRUE(r.read(f));
  EXPECT_GT(psnr(f(cv::Rect({0, 0}, size)), in[0]), 30.0);
  // The padding repeats the last column and row.
  EXPECT_LT(cv::norm(f.col(301), f.col(300), cv::NORM_L1) / 200, 6.0);
}

TEST(Video, Mp4WithAudioHasAacStreamOfTheRightLength) {
  TempDir dir;
  const std::string wav = dir / "tone.wav", path = dir / "sound.mp4";
  const fap::Rational rate{30000, 1001};
  const int n = 60;
  const double seconds = n * 1001.0 / 30000.0;
  write_wav(wav, seconds);
  VideoOptions o;
  o.rate = rate;
  o.preset = "ultrafast";
  o.audio = wav;
  std::vector<std::string> warnings;
  o.warn = [&](const std::string& s) { warnings.push_back(s); };
  auto in = frames(n, {256, 300});
  auto w = open_video(path, {256, 300}, o);
  for (const auto& f : in) w->write(f);
  w->finish();
  EXPECT_TRUE(warnings.empty()) << warnings.front();

  VideoReader r(path);
  auto a = r.audio();
  ASSERT_TRUE(a.present);
  EXPECT_EQ(a.codec, "aac");
  EXPECT_EQ(a.sample_rate, 44100);
  EXPECT_EQ(a.channels, 2);
  EXPECT_NEAR(a.duration, seconds, 1001.0 / 30000.0);
  EXPECT_EQ(r.rate(), rate);
  cv::Mat f;
  int count = 0;
  while (r.read(f)) ++count;
  EXPECT_EQ(count, n);
}

TEST(Video, SoundLongerThanVideoWarns) {
  TempDir dir;
  const std::string wav = dir / "long.wav", path = dir / "long.mkv";
  write_wav(wav, 2.0, 48000, 1);
  VideoOptions o;
  o.rate = {25, 1};
  o.audio = wav;
  std::vector<std::string> warnings;
  o.warn = [&](const std::string& s) { warnings.push_back(s); };
  auto in = frames(10, {128, 150});
  auto w = open_video(path, {128, 150}, o);
  for (const auto& f : in) w->write(f);
  w->finish();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("differ by more than a frame"), std::string::npos) << warnings[0];
  VideoReader r(path);
  EXPECT_TRUE(r.audio().present);
  EXPECT_EQ(r.audio().channels, 1);
}

TEST(Video, UnwritablePathFailsClearlyAndLeavesNothing) {
  TempDir dir;
  const std::string path = dir / "missing-dir/out.mp4";
  try {
    open_video(path, {64, 64});
    FAIL() << "no error";
  } catch (const VideoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot open for writing"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_THROW(open_video(dir / "missing-dir/f.png", {64, 64}), VideoError);
  EXPECT_EQ(dir.count(), 0u);
}

TEST(Video, BadEncoderOptionFailsClearlyAndLeavesNothing) {
  TempDir dir;
  const std::string path = dir / "bad.mp4";
  auto expect_error = [&](const VideoOptions& o, const std::string& words) {
    try {
      open_video(path, {64, 64}, o);
      ADD_FAILURE() << "no error for " << words;
    } catch (const VideoError& e) {
      std::printf("  error: %s\n", e.what());
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(path));
  };
  VideoOptions bad_preset;
  bad_preset.preset = "superfastest";
  expect_error(bad_preset, "superfastest");
  VideoOptions bad_crf;
  bad_crf.crf = 99;
  expect_error(bad_crf, "crf 99");
  VideoOptions unknown;
  unknown.codec_options["no-such-option"] = "1";
  expect_error(unknown, "no-such-option");
  VideoOptions bad_rate;
  bad_rate.rate = {0, 1};
  expect_error(bad_rate, "frame rate");
  VideoOptions no_sound;
  no_sound.audio = dir / "nothing.wav";
  expect_error(no_sound, "nothing.wav");
  EXPECT_EQ(dir.count(), 0u);
}

TEST(Video, WriterDestroyedWithoutFinishRemovesTheFile) {
  TempDir dir;
  for (std::string name : {"a.mp4", "a.mkv", "a.png"}) {
    {
      auto w = open_video(dir / name, {64, 64});
      for (const auto& f : frames(3, {64, 64})) w->write(f);
      EXPECT_THROW(w->write(cv::Mat(32, 32, CV_8UC3)), VideoError);
    }
    EXPECT_EQ(dir.count(), 0u) << name;
  }
}

TEST(Video, PngSequenceIsExact) {
  TempDir dir;
  auto in = frames(3, {101, 77});
  auto w = open_video(dir / "f.png", {101, 77});
  for (const auto& f : in) w->write(f);
  EXPECT_FALSE(fs::exists(dir / "f_000000.png"));  // only complete after finish()
  w->finish();
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "f_%06d.png", i);
    cv::Mat back = cv::imread(dir / name, cv::IMREAD_COLOR);
    ASSERT_FALSE(back.empty()) << name;
    EXPECT_EQ(cv::norm(back, in[i], cv::NORM_INF), 0);
  }
  EXPECT_EQ(dir.count(), 3u);
}

TEST(Video, ExrSequenceIsLinearHalfFloat) {
  TempDir dir;
  auto in = frames(2, {64, 48});
  auto w = open_video(dir / "e_%03d.exr", {64, 48});
  for (const auto& f : in) w->write(f);
  w->finish();
  auto img = OIIO::ImageInput::open(dir / "e_001.exr");
  ASSERT_TRUE(img);
  const auto& spec = img->spec();
  EXPECT_EQ(spec.width, 64);
  EXPECT_EQ(spec.nchannels, 3);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::HALF);
  std::vector<float> px(64 * 48 * 3);
  ASSERT_TRUE(img->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, px.data()));
  int worst = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c) {
        double v = px[(y * 64 + x) * 3 + c];
        double s = v <= 0.0031308 ? v * 12.92 : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
        worst = std::max(worst, std::abs(int(std::lround(s * 255)) - int(in[1].at<cv::Vec3b>(y, x)[2 - c])));
      }
  EXPECT_EQ(worst, 0);
}

TEST(Video, ReaderErrorsNameTheFile) {
  TempDir dir;
  try {
    VideoReader r(dir / "none.mp4");
    FAIL();
  } catch (const VideoError& e) {
    EXPECT_NE(std::string(e.what()).find("none.mp4"), std::string::npos);
  }
  std::ofstream(dir / "junk.mp4") << "not a video at all";
  EXPECT_THROW(VideoReader r(dir / "junk.mp4"), VideoError);
}
