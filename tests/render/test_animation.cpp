// The animation (render/animation.h) as a program embedding the library uses it: faces side
// by side, the frame loop into a real video file, the warning for FAPs the mesh cannot show,
// and the contact sheet. On the real default face.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <optional>

#include "fap/fap.h"
#include "render/animation.h"
#include "render/video.h"
#include "tests/render/default_face_photo.h"

using namespace feri::render;
namespace fs = std::filesystem;

namespace {

using fixtures::face;
using fixtures::photo;

// Three frames: at rest, the jaw open, the tongue out (which the mesh cannot show).
std::string three_frames() {
  fap::Stream s;
  s.header.name = "animation";
  s.header.declared = 3;
  for (int i = 0; i < 3; ++i) {
    fap::Frame f;
    f.number = i;
    f.set(3, i == 1 ? 400 : 0);
    if (i == 2) f.set(44, 100);
    s.frames.push_back(f);
  }
  return fap::write_string(s);
}

}  // namespace

TEST(Animation, FacesSideBySideAtTheFirstFacesHeight) {
  AnimationOptions o;
  o.crop_faces = true;
  Animation a({face(), face()}, o);
  const cv::Rect crop = face_crop(face(), photo().size());
  ASSERT_EQ(a.size(), cv::Size(2 * crop.width, crop.height));
  const cv::Mat& out = a.render(fap::Frame{});
  for (int k = 0; k < 2; ++k)
    EXPECT_EQ(cv::norm(out(cv::Rect(k * crop.width, 0, crop.width, crop.height)), photo()(crop), cv::NORM_INF), 0.0) << k;
}

TEST(Animation, OutputSizeScalesTheRow) {
  AnimationOptions o;
  o.size = {128, 100};
  Animation a({face()}, o);
  EXPECT_EQ(a.size(), cv::Size(128, 100));
  EXPECT_EQ(a.render(fap::Frame{}).size(), cv::Size(128, 100));
}

TEST(Animation, RunWritesEveryFrameAndWarnsOnceAboutFapsItCannotShow) {
  const std::string text = three_frames();
  fap::Source reader = fap::Source::from_memory(text, "three.fap");
  std::vector<std::string> warnings;
  AnimationOptions o;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  Animation a({face()}, o);
  const fs::path out = fs::temp_directory_path() / ("feri-animation-" + std::to_string(getpid()) + ".mkv");
  VideoOptions vo;
  vo.rate = reader.header().rate;
  std::vector<int64_t> seen;
  {
    std::unique_ptr<VideoWriter> w = open_video(out.string(), a.size(), vo);
    EXPECT_EQ(a.run(reader, *w, [&](int64_t i, const cv::Mat&) { seen.push_back(i); }), 3);
    w->finish();
  }
  EXPECT_EQ(seen, (std::vector<int64_t>{0, 1, 2}));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("three.fap: FAP 44"), std::string::npos) << warnings[0];

  VideoReader back(out.string());
  cv::Mat f0, f1;
  ASSERT_TRUE(back.read(f0));
  ASSERT_TRUE(back.read(f1));
  EXPECT_EQ(cv::norm(f0, photo(), cv::NORM_INF), 0.0);  // FFV1 is lossless: the photo itself
  EXPECT_GT(cv::norm(f1, photo(), cv::NORM_INF), 0.0);  // the open jaw
  fs::remove(out);
}

TEST(Animation, APhotoThatDisagreesWithItsModelNamesThePhoto) {
  FaceModel m = face();
  m.photo.width += 2;
  try {
    Animation a({m});
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(face().photo.path.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(Animation({}), std::invalid_argument);
}

TEST(Animation, ContactSheetHoldsEightFramesARow) {
  std::vector<cv::Mat> frames(10, cv::Mat(90, 120, CV_8UC3, cv::Scalar(0, 0, 0)));
  const cv::Mat sheet = contact_sheet(frames, 5);
  EXPECT_EQ(sheet.size(), cv::Size(8 * 40, 2 * 30));
  EXPECT_TRUE(contact_sheet({}, 5).empty());
}
