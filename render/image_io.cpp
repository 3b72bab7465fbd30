#include "render/image_io.h"

#include <OpenImageIO/imageio.h>
#include <opencv2/imgproc.hpp>
#include <algorithm>
#include <cstdint>
#include <cctype>
#include <fstream>
#include <memory>
#include <string_view>
#include <system_error>
#include <vector>

namespace feri::render {
namespace fs = std::filesystem;
namespace {

constexpr int64_t kMaxPixels = 250'000'000;  // beyond the largest camera sensors

[[noreturn]] void fail(const fs::path& path, const std::string& why) {
  throw ImageError(path.string() + ": cannot read the image: " + why);
}

bool ends_with_jpeg_eoi(const fs::path& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamoff size = in.tellg();
  const std::streamoff tail = std::min<std::streamoff>(size, 4096);  // allow trailing padding
  std::string buf(size_t(tail), '\0');
  in.seekg(size - tail);
  in.read(buf.data(), tail);
  return buf.find("\xFF\xD9") != std::string::npos;
}

// Turns the stored pixels upright by their EXIF/TIFF orientation (1-8). Done here, not by
// OIIO::ImageBufAlgo::reorient, which in OpenImageIO 2.4 swaps 5 (transpose) and 7
// (transverse; OpenImageIO issue 4661).
cv::Mat upright(const cv::Mat& m, int orientation) {
  cv::Mat r;
  switch (orientation) {
    case 2: cv::flip(m, r, 1); break;
    case 3: cv::rotate(m, r, cv::ROTATE_180); break;
    case 4: cv::flip(m, r, 0); break;
    case 5: cv::transpose(m, r); break;
    case 6: cv::rotate(m, r, cv::ROTATE_90_CLOCKWISE); break;
    case 7: cv::transpose(m, r), cv::rotate(r, r, cv::ROTATE_180); break;
    case 8: cv::rotate(m, r, cv::ROTATE_90_COUNTERCLOCKWISE); break;
    default: r = m;  // 1, or a value outside the standard: as stored
  }
  return r;
}

std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> out;
  for (size_t at = 0; at <= s.size();) {
    size_t end = std::min(s.find(sep, at), s.size());
    if (end > at) out.emplace_back(s.substr(at, end - at));
    at = end + 1;
  }
  return out;
}

// Every OpenImageIO input format but its movie reader: videos go through VideoReader (OIIO's
// FFmpeg plugin decodes with a libav of its own, and aborts closing some MP4 files).
bool movie_format(const std::string& f) { return f == "ffmpeg" || f == "null"; }

// The still-image formats whose plugin claims the file's extension.
std::vector<std::string> formats_by_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  std::vector<std::string> with_ext;
  for (const std::string& entry : split(OIIO::get_string_attribute("extension_list"), ';')) {
    const size_t colon = entry.find(':');
    if (colon == std::string::npos) continue;
    for (const std::string& e : split(std::string_view(entry).substr(colon + 1), ','))
      if (e == ext && !movie_format(entry.substr(0, colon))) with_ext.push_back(entry.substr(0, colon));
  }
  return with_ext;
}

std::vector<std::string> still_formats(const fs::path& path) {
  std::vector<std::string> all = split(OIIO::get_string_attribute("input_format_list"), ','), first, rest;
  const std::vector<std::string> with_ext = formats_by_extension(path);  // tried first
  for (const std::string& f : all) {
    if (movie_format(f)) continue;
    (std::find(with_ext.begin(), with_ext.end(), f) != with_ext.end() ? first : rest).push_back(f);
  }
  first.insert(first.end(), rest.begin(), rest.end());
  return first;
}

// The still-image reader that takes the file, by content; null when none does.
std::unique_ptr<OIIO::ImageInput> still_input(const fs::path& path) {
  for (const std::string& f : still_formats(path)) {
    auto in = OIIO::ImageInput::create(f);
    const bool takes = in && in->valid_file(path.string());
    OIIO::geterror();  // the plugins that declined leave messages behind
    if (takes) return in;
  }
  return nullptr;
}

// Decodes to float RGB in [0, 1], upright. Float keeps 16-bit sources exact enough.
cv::Mat read_rgb32f(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "it is a directory");
  if (!fs::exists(path, ec)) fail(path, "no such file");
  std::unique_ptr<OIIO::ImageInput> in = still_input(path);
  if (!in) fail(path, "not a still image OpenImageIO can read");
  OIIO::ImageSpec spec;
  if (!in->open(path.string(), spec)) {
    std::string e = in->geterror();
    fail(path, e.empty() ? "not an image OpenImageIO can read" : e);
  }
  const int w = spec.width, h = spec.height, nc = spec.nchannels;
  if (w <= 0 || h <= 0 || nc <= 0) fail(path, "empty image");
  // A header can declare any size; the decode below holds 16 bytes per pixel.
  if (int64_t(w) * h > kMaxPixels)
    fail(path, std::to_string(w) + " x " + std::to_string(h) + " pixels is beyond the " +
                   std::to_string(kMaxPixels / 1000000) + "-megapixel limit");
  // Decode everything now so that a truncated or corrupt file fails here, not later.
  cv::Mat all(h, w, CV_32FC(std::min(nc, 4)));
  if (!in->read_image(0, 0, 0, std::min(nc, 4), OIIO::TypeDesc::FLOAT, all.data) || in->has_error()) {
    std::string e = in->geterror();
    if (e.empty()) e = OIIO::geterror();
    fail(path, e.empty() ? "the pixels cannot be decoded" : e);
  }
  // libjpeg reports a truncated file only as a warning; OIIO passes it through as an error
  // string after a "successful" read.
  if (std::string e = OIIO::geterror(); !e.empty()) fail(path, e);
  // ...and OIIO 2.4 does not even do that: it fills the missing rows with grey. A JPEG
  // ends with its EOI marker (FF D9); entropy-coded data never holds it (FF is stuffed).
  if (std::string_view(in->format_name()) == "jpeg" && !ends_with_jpeg_eoi(path))
    fail(path, "the JPEG file is truncated (no end-of-image marker)");
  in->close();

  const bool cmyk = nc >= 4 && spec.channelnames.size() >= 4 && spec.channelnames[0] == "C" &&
                    spec.channelnames[1] == "M" && spec.channelnames[2] == "Y" && spec.channelnames[3] == "K";
  cv::Mat rgb(h, w, CV_32FC3);
  for (int y = 0; y < h; ++y) {
    const float* s = all.ptr<float>(y);
    cv::Vec3f* d = rgb.ptr<cv::Vec3f>(y);
    const int step = all.channels();
    for (int x = 0; x < w; ++x, s += step) {
      if (cmyk) {
        const float k = 1 - s[3];
        d[x] = {(1 - s[0]) * k, (1 - s[1]) * k, (1 - s[2]) * k};
      } else if (step >= 3) {
        d[x] = {s[0], s[1], s[2]};  // associated alpha (over black); the alpha itself is dropped
      } else {
        d[x] = {s[0], s[0], s[0]};  // grey (and grey + alpha)
      }
    }
  }
  return upright(rgb, spec.get_int_attribute("Orientation", 1));
}

}  // namespace

bool is_still_image(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && (!formats_by_extension(path).empty() || still_input(path) != nullptr);
}

cv::Mat read_image_bgr32f(const fs::path& path) {
  cv::Mat rgb = read_rgb32f(path), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::min(cv::max(bgr, 0.0), 1.0, bgr);
  return bgr;
}

cv::Mat read_image_bgr8(const fs::path& path) {
  cv::Mat f = read_image_bgr32f(path), out;
  f.convertTo(out, CV_8UC3, 255.0);
  return out;
}

}  // namespace feri::render
