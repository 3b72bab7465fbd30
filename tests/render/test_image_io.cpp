// Reading photos (issue 3): 16-bit PNG and TIFF, grey, RGBA, CMYK and EXIF orientation,
// each from a file written at test time with OpenImageIO from grace_hopper.jpg.
#include <gtest/gtest.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <cstdio>
#include <fstream>
#include <functional>
#include <opencv2/imgproc.hpp>

#include "tests/fit/fit_common.h"

namespace fs = std::filesystem;
using namespace feri::render;
using feri::data::Item;

namespace {

// A folder of this test run's images, removed when the tests end.
fs::path scratch(const std::string& name) {
  static const struct Dir {
    fs::path path = fs::temp_directory_path() / ("feri-image-io-" + std::to_string(getpid()));
    Dir() { fs::create_directories(path); }
    ~Dir() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  } dir;
  return dir.path / name;
}

const cv::Mat& grace() {
  static const cv::Mat m = read_image_bgr8(feri::data::require(Item::DefaultFace));
  return m;
}

// Writes an OpenCV matrix (grey, BGR or BGRA; 8 or 16 bit) with OpenImageIO, RGB order.
void write(const fs::path& path, const cv::Mat& m, const std::function<void(OIIO::ImageSpec&)>& attrs = {}) {
  cv::Mat rgb;
  if (m.channels() == 3) cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB);
  else if (m.channels() == 4) cv::cvtColor(m, rgb, cv::COLOR_BGRA2RGBA);
  else rgb = m.clone();
  const OIIO::TypeDesc type = m.depth() == CV_16U ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
  OIIO::ImageSpec spec(m.cols, m.rows, m.channels(), type);
  if (attrs) attrs(spec);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out) << path << ": " << OIIO::geterror();
  ASSERT_TRUE(out->open(path.string(), spec)) << path << ": " << out->geterror();
  ASSERT_TRUE(out->write_image(type, rgb.data)) << path << ": " << out->geterror();
  ASSERT_TRUE(out->close()) << path << ": " << out->geterror();
}

double max_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat fa, fb;
  a.convertTo(fa, CV_64F), b.convertTo(fb, CV_64F);
  return cv::norm(fa, fb, cv::NORM_INF);
}

FaceModel fit_file(const fs::path& path) { return fit_photo(path, feri::test::detector()); }

struct Drift {
  double rms = 0, max = 0;
};
Drift drift(const FaceModel& a, const FaceModel& b) {
  Drift d;
  double ss = 0;
  for (const auto& [id, p] : a.feature_points) {
    const double e = cv::norm(b.feature_points.at(id) - p);
    ss += e * e, d.max = std::max(d.max, e);
  }
  d.rms = std::sqrt(ss / double(a.feature_points.size()));
  return d;
}

}  // namespace

TEST(ImageIo, SixteenBitPngAndTiffReadLikeTheEightBitPhoto) {
  cv::Mat g16;
  grace().convertTo(g16, CV_16UC3, 257);  // 8-bit v -> 16-bit v * 257: the same intensities
  for (const char* name : {"grace16.png", "grace16.tif"}) {
    const fs::path p = scratch(name);
    write(p, g16);
    EXPECT_EQ(max_abs_diff(read_image_bgr8(p), grace()), 0) << name;
    cv::Mat f;
    grace().convertTo(f, CV_32FC3, 1.0 / 255);
    EXPECT_LT(max_abs_diff(read_image_bgr32f(p), f), 1e-6) << name;
  }
  // Real 16-bit detail (values between the 8-bit steps) survives in float, rounds in 8 bit.
  cv::Mat fine = g16.clone();
  for (int y = 0; y < fine.rows; ++y)
    for (int x = 0; x < fine.cols; ++x) {
      cv::Vec3w& v = fine.at<cv::Vec3w>(y, x);
      for (int c = 0; c < 3; ++c) v[c] = cv::saturate_cast<ushort>(v[c] + (x * 7 + y * 3 + c * 11) % 128);
    }
  const fs::path p = scratch("fine16.tif");
  write(p, fine);
  cv::Mat expect_f, expect_8;
  fine.convertTo(expect_f, CV_32FC3, 1.0 / 65535);
  fine.convertTo(expect_8, CV_8UC3, 255.0 / 65535);
  EXPECT_LT(max_abs_diff(read_image_bgr32f(p), expect_f), 1e-6);
  EXPECT_LE(max_abs_diff(read_image_bgr8(p), expect_8), 1);
}

TEST(ImageIo, GreyIsReplicatedAndFitsLikeTheColourPhoto) {
  cv::Mat grey, grey16;
  cv::cvtColor(grace(), grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey16, CV_16U, 257);
  const fs::path png = scratch("grey.png"), tif = scratch("grey16.tif");
  write(png, grey);
  write(tif, grey16);
  for (const fs::path& p : {png, tif}) {
    const cv::Mat m = read_image_bgr8(p);
    ASSERT_EQ(m.type(), CV_8UC3) << p;
    std::vector<cv::Mat> ch;
    cv::split(m, ch);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(max_abs_diff(ch[c], grey), 0) << p << " channel " << c;
  }
  // The fit works on grey anyway: the grey photo gives the colour photo's fit.
  const Drift d = drift(fit_file(feri::data::require(Item::DefaultFace)), fit_file(png));
  EXPECT_LT(d.max, 0.05) << "RMS " << d.rms;
}

// Alpha is not a photo's business: colours come composited over black (OpenImageIO's
// associated alpha), the alpha channel itself is dropped.
TEST(ImageIo, AlphaIsCompositedOverBlackAndDropped) {
  cv::Mat rgba;
  cv::cvtColor(grace(), rgba, cv::COLOR_BGR2BGRA);
  const fs::path opaque = scratch("opaque.png");
  write(opaque, rgba);
  EXPECT_EQ(max_abs_diff(read_image_bgr8(opaque), grace()), 0);

  cv::Mat half = rgba.clone();
  for (int y = 0; y < half.rows / 2; ++y)
    for (int x = 0; x < half.cols; ++x) half.at<cv::Vec4b>(y, x)[3] = 128;
  const fs::path p = scratch("half.png");
  write(p, half, [](OIIO::ImageSpec& s) { s.attribute("oiio:UnassociatedAlpha", 1); });  // as PNG stores it
  const cv::Mat m = read_image_bgr8(p);
  const cv::Rect top(0, 0, m.cols, m.rows / 2), bottom(0, m.rows / 2, m.cols, m.rows - m.rows / 2);
  cv::Mat expect;
  grace()(top).convertTo(expect, CV_8UC3, 128.0 / 255);
  EXPECT_LE(max_abs_diff(m(top), expect), 1);
  EXPECT_EQ(max_abs_diff(m(bottom), grace()(bottom)), 0);

  cv::Mat grey, ga;
  cv::cvtColor(grace(), grey, cv::COLOR_BGR2GRAY);
  cv::Mat alpha(grey.size(), CV_8U, cv::Scalar(255));
  cv::merge(std::vector<cv::Mat>{grey, alpha}, ga);  // grey + alpha: two channels
  const fs::path gp = scratch("grey-alpha.png");
  write(gp, ga);
  std::vector<cv::Mat> ch;
  cv::split(read_image_bgr8(gp), ch);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(max_abs_diff(ch[c], grey), 0) << "channel " << c;
}

TEST(ImageIo, CmykTiffIsConvertedToRgb) {
  const fs::path p = scratch("cmyk.tif");
  write(p, grace(), [](OIIO::ImageSpec& s) { s.attribute("tiff:ColorSpace", "CMYK"); });
  {  // The file really holds four inks (OpenImageIO converts RGB to CMYK when writing).
    OIIO::ImageSpec raw;
    raw.attribute("oiio:RawColor", 1);
    auto in = OIIO::ImageInput::open(p.string(), &raw);
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_EQ(in->spec().nchannels, 4);
    EXPECT_EQ(in->spec().get_int_attribute("tiff:PhotometricInterpretation"), 5);  // separated
  }
  EXPECT_LE(max_abs_diff(read_image_bgr8(p), grace()), 1);
}

// EXIF/TIFF orientation: the file stores the photo turned, the tag says how to turn it
// back; the reader hands out the upright photo.
TEST(ImageIo, OrientationTagsAreHonoured) {
  const cv::Mat& up = grace();
  for (int o = 1; o <= 8; ++o) {
    cv::Mat stored;  // what a camera writes for orientation o: the inverse of the tag's turn
    switch (o) {
      case 1: stored = up.clone(); break;
      case 2: cv::flip(up, stored, 1); break;
      case 3: cv::rotate(up, stored, cv::ROTATE_180); break;
      case 4: cv::flip(up, stored, 0); break;
      case 5: cv::transpose(up, stored); break;
      case 6: cv::rotate(up, stored, cv::ROTATE_90_COUNTERCLOCKWISE); break;
      case 7: cv::rotate(up, stored, cv::ROTATE_90_CLOCKWISE), cv::flip(stored, stored, 0); break;  // anti-transpose
      case 8: cv::rotate(up, stored, cv::ROTATE_90_CLOCKWISE); break;
    }
    const fs::path p = scratch("orient" + std::to_string(o) + ".tif");
    write(p, stored, [o](OIIO::ImageSpec& s) { s.attribute("Orientation", o); });
    const cv::Mat m = read_image_bgr8(p);
    ASSERT_EQ(m.size(), up.size()) << "orientation " << o;
    EXPECT_EQ(max_abs_diff(m, up), 0) << "orientation " << o;
  }
}

TEST(ImageIo, AHugeDeclaredSizeIsRefusedBeforeDecoding) {
  // 20,000 x 20,000 in a 20-byte header: decoding would ask for 6.4 GB.
  const fs::path p = scratch("huge.ppm");
  {
    std::ofstream out(p, std::ios::binary);
    out << "P6\n20000 20000\n255\n" << std::string(30, '\x7f');
  }
  try {
    read_image_bgr8(p);
    FAIL() << "a 400-megapixel header was read";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("20000 x 20000 pixels"), std::string::npos) << e.what();
  }
}

TEST(Fit, ExifRotatedJpegFitsLikeTheUprightPhoto) {
  // A camera held sideways: the JPEG stores the photo turned 90 degrees, EXIF Orientation 6.
  cv::Mat stored;
  cv::rotate(grace(), stored, cv::ROTATE_90_COUNTERCLOCKWISE);
  const fs::path turned = scratch("turned.jpg"), upright = scratch("upright.jpg");
  auto jpeg = [](int orientation) {
    return [orientation](OIIO::ImageSpec& s) {
      s.attribute("Compression", "jpeg:95");
      s.attribute("Orientation", orientation);
    };
  };
  write(turned, stored, jpeg(6));
  write(upright, grace(), jpeg(1));  // the same JPEG round trip, upright
  const FaceModel a = fit_file(upright), b = fit_file(turned);
  EXPECT_EQ(b.photo.width, 512);
  EXPECT_EQ(b.photo.height, 600);
  const Drift d = drift(a, b);
  std::printf("EXIF-rotated JPEG vs upright: feature points RMS %.2f px, max %.2f px\n", d.rms, d.max);
  EXPECT_LT(d.rms, 1.0);
  EXPECT_LT(d.max, 3.0);
}
