// `feri fit` end to end: outputs, several photos, bad input.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "render/data_paths.h"

namespace fs = std::filesystem;
using feri::data::Item;

namespace {

struct CmdResult {
  int code;
  std::string out;
};
CmdResult run(const std::string& args) {
  std::string cmd = std::string(FERI_BIN) + " fit " + args + " 2>&1";
  CmdResult r{-1, ""};
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

fs::path scratch_dir() { return fs::temp_directory_path() / ("feri-fit-cli-" + std::to_string(getpid())); }

fs::path scratch(const std::string& name) {
  fs::create_directories(scratch_dir());
  return scratch_dir() / name;
}

// The scratch folder goes when the test process ends.
struct RemoveScratch : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch_dir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const remove_scratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

// Quoted for the shell (built by appending: GCC 12 warns falsely about "'" + s + "'").
std::string q(const fs::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}

}  // namespace

TEST(FitCli, WritesModelAndOverlay) {
  const fs::path photo = feri::data::require(Item::DefaultFace);
  const fs::path json = scratch("grace.json"), png = scratch("grace.png");
  const CmdResult r = run(q(photo) + " -o " + q(json) + " --debug " + q(png));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("RMS landmark residual"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Ceres iterations"), std::string::npos) << r.out;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["format"], "feri-face-model");
  EXPECT_EQ(j["landmarks"].size(), 68u);
  EXPECT_GT(fs::file_size(png), 10000u);
}

TEST(FitCli, SeveralPhotosLoadTheModelsOnce) {
  const fs::path a = feri::data::require(Item::DefaultFace);
  const fs::path b = scratch("copy.jpg");
  fs::copy_file(a, b, fs::copy_options::overwrite_existing);
  const fs::path dir = scratch("many/");
  const CmdResult r = run(q(a) + " " + q(b) + " -o " + q(dir));
  ASSERT_EQ(r.code, 0) << r.out;
  size_t loads = 0;
  for (size_t at = 0; (at = r.out.find("models loaded", at)) != std::string::npos; ++at) ++loads;
  EXPECT_EQ(loads, 1u) << r.out;
  EXPECT_TRUE(fs::exists(dir / "grace_hopper.json"));
  EXPECT_TRUE(fs::exists(dir / "copy.json"));
}

void expect_refused(const fs::path& photo, const std::string& why) {
  const fs::path out = scratch("refused.json");
  fs::remove(out);
  const CmdResult r = run(q(photo) + " -o " + q(out));
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_NE(r.out.find(photo.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(why), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out)) << "partial output left behind";
  for (const auto& e : fs::directory_iterator(out.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".part"), std::string::npos) << e.path();
}

TEST(FitCli, BadInputIsAClearError) {
  const fs::path text = scratch("not-an-image.jpg");
  std::ofstream(text) << "hello, I am not a JPEG\n";
  expect_refused(text, "cannot read the image");

  const fs::path photo = feri::data::require(Item::DefaultFace);
  const fs::path cut = scratch("truncated.jpg");
  {
    std::ifstream in(photo, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size() / 2));
  }
  expect_refused(cut, "cannot read the image");

  expect_refused(scratch(""), "is a directory");
  expect_refused(scratch("missing.jpg"), "no such file");
}

TEST(FitCli, PhotosWithoutOneFaceAreClearErrors) {
  const fs::path blank = scratch("blank.png");
  cv::imwrite(blank.string(), cv::Mat(600, 512, CV_8UC3, cv::Scalar(128, 128, 128)));
  expect_refused(blank, "no face found");

  const fs::path tiny = scratch("tiny.png");
  cv::imwrite(tiny.string(), cv::Mat(20, 30, CV_8UC3, cv::Scalar(0, 0, 0)));
  expect_refused(tiny, "the image is too small (30x20)");

  const cv::Mat one = cv::imread(feri::data::require(Item::DefaultFace).string());
  cv::Mat two;
  cv::hconcat(one, one, two);
  const fs::path pair = scratch("two-faces.png");
  cv::imwrite(pair.string(), two);
  expect_refused(pair, "2 faces found");
  expect_refused(pair, "--face N or --largest");
  // ...and either choice fits one of them.
  for (const std::string choice : {"--largest", "--face 1"}) {
    const fs::path out = scratch("chosen.json");
    fs::remove(out);
    const CmdResult r = run(q(pair) + " " + choice + " -o " + q(out));
    EXPECT_EQ(r.code, 0) << choice << ": " << r.out;
    EXPECT_TRUE(fs::exists(out)) << choice;
  }
}

// One bad photo among several: the others are still fitted (models loaded once), the
// bad one is named, and the command fails.
TEST(FitCli, ABadPhotoAmongSeveral) {
  const fs::path a = feri::data::require(Item::DefaultFace);
  const fs::path bad = scratch("bad.jpg");
  std::ofstream(bad) << "not a JPEG";
  const fs::path b = scratch("second.jpg");
  fs::copy_file(a, b, fs::copy_options::overwrite_existing);
  const fs::path dir = scratch("mixed/");
  fs::remove_all(dir);
  const CmdResult r = run(q(a) + " " + q(bad) + " " + q(b) + " -o " + q(dir));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(bad.string() + ": cannot read the image"), std::string::npos) << r.out;
  size_t loads = 0;
  for (size_t at = 0; (at = r.out.find("models loaded", at)) != std::string::npos; ++at) ++loads;
  EXPECT_EQ(loads, 1u) << r.out;
  EXPECT_TRUE(fs::exists(dir / "grace_hopper.json"));
  EXPECT_TRUE(fs::exists(dir / "second.json"));
  EXPECT_FALSE(fs::exists(dir / "bad.json"));
}
