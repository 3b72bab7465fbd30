#include "render/image_sequence.h"

#include <OpenImageIO/imageio.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "render/libav.h"

namespace feri::render {
namespace {

using libav::fail;
using libav::validate_rate;

class SequenceWriter final : public VideoWriter {
 public:
  SequenceWriter(const std::string& path, cv::Size size, const VideoOptions& o, bool exr)
      : VideoWriter(path, size), exr_(exr) {
    if (!o.audio.empty()) fail(path, "a frame sequence cannot carry a sound track (use .mp4 or .mkv)");
    if (o.fd >= 0) fail(path, "a frame sequence is many files: it cannot go into one file or a pipe");
    validate_rate(path, o.rate);
    if (path.find('%') != std::string::npos) {
      pattern_ = path;
    } else {
      std::filesystem::path p(path);
      pattern_ = (p.parent_path() / (p.stem().string() + "_%06d" + p.extension().string())).string();
    }
    // Check the pattern has exactly one integer conversion and nothing else.
    char a[4096], b[4096];
    if (std::snprintf(a, sizeof a, pattern_.c_str(), 0) < 0 || std::snprintf(b, sizeof b, pattern_.c_str(), 1) < 0 ||
        std::string(a) == std::string(b) || std::count(pattern_.begin(), pattern_.end(), '%') != 1)
      fail(path, "the frame file pattern must contain one %d (e.g. frame_%05d.png)");
    std::filesystem::path dir = std::filesystem::path(a).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir)) fail(path, "no such directory: " + dir.string());
    if (exr_) {
      lut_.resize(256);
      for (int i = 0; i < 256; ++i) {
        double c = i / 255.0;
        lut_[i] = float(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
      }
    }
  }
  ~SequenceWriter() override {
    if (!finished_)
      for (const auto& [tmp, final_name] : written_) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
      }
  }

  void write(const cv::Mat& bgr) override {
    check_frame(bgr);
    char name[4096];
    std::snprintf(name, sizeof name, pattern_.c_str(), int(frames_));
    const std::string final_name = name, tmp = final_name + ".part";
    auto out = OIIO::ImageOutput::create(exr_ ? "openexr" : "png");
    if (!out) fail(final_name, "OpenImageIO cannot write " + std::string(exr_ ? "EXR" : "PNG") + ": " + OIIO::geterror());
    OIIO::ImageSpec spec(size_.width, size_.height, 3, exr_ ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8);
    if (exr_) spec.attribute("compression", "zip");
    if (!out->open(tmp, spec)) fail(final_name, "cannot open for writing: " + out->geterror());
    written_.emplace_back(tmp, final_name);
    bool ok;
    if (exr_) {
      rgbf_.resize(size_t(size_.width) * size_.height * 3);
      float* d = rgbf_.data();
      for (int y = 0; y < size_.height; ++y) {
        const uchar* s = bgr.ptr(y);
        for (int x = 0; x < size_.width; ++x, s += 3, d += 3) d[0] = lut_[s[2]], d[1] = lut_[s[1]], d[2] = lut_[s[0]];
      }
      ok = out->write_image(OIIO::TypeDesc::FLOAT, rgbf_.data());
    } else {
      cv::cvtColor(bgr, rgb_, cv::COLOR_BGR2RGB);
      ok = out->write_image(OIIO::TypeDesc::UINT8, rgb_.data, 3, rgb_.step[0]);
    }
    if (!ok || !out->close()) fail(final_name, "cannot write: " + out->geterror());
    ++frames_;
  }

  void finish() override {
    if (finished_) return;
    for (const auto& [tmp, final_name] : written_) {
      std::error_code ec;
      std::filesystem::rename(tmp, final_name, ec);
      if (ec) fail(final_name, "cannot rename from " + tmp + ": " + ec.message());
    }
    finished_ = true;
  }

 private:
  bool exr_;
  std::string pattern_;
  std::vector<std::pair<std::string, std::string>> written_;
  std::vector<float> lut_, rgbf_;
  cv::Mat rgb_;
  bool finished_ = false;
};

}  // namespace

std::unique_ptr<VideoWriter> open_image_sequence(const std::string& path, cv::Size size, const VideoOptions& options,
                                                 bool exr) {
  return std::make_unique<SequenceWriter>(path, size, options, exr);
}

}  // namespace feri::render
