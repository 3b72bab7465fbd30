// libFuzzer target for the photo reader (render/image_io.h), which `feri fit` and `render
// --photo` hand every still image: any input either decodes to an upright 8-bit BGR image or
// raises ImageError naming the file. The first byte picks the file's extension, so that each
// format's reader is tried first as it is for users' files; the rest is the content.
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "render/image_io.h"

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "fuzz_image_reader: %s\n", what);
  std::abort();
}

// Above this the decode is a memory test, not a parser test: libFuzzer's malloc limit would
// report the (legitimate) buffer of a huge declared image as a finding.
constexpr int64_t kMaxPixels = int64_t(1) << 22;

bool declared_too_large(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  OIIO::geterror();
  if (!in) return false;
  const OIIO::ImageSpec& s = in->spec();
  return int64_t(s.width) * s.height > kMaxPixels || s.nchannels > 64;
}

}  // namespace

// OpenImageIO 2.4 keeps some readers' error strings past the reader's life (ImageInput::
// geterror); that is its leak, not ours.
extern "C" const char* __lsan_default_suppressions() { return "leak:libOpenImageIO.so\n"; }

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const kExtensions[] = {".jpg", ".png", ".tif", ".bmp", ".webp", ".exr", ".pnm", ".tga", ""};
  constexpr size_t kKinds = sizeof kExtensions / sizeof kExtensions[0];
  if (size == 0) return 0;
  static const std::string dir = [] {
    char templ[] = "/tmp/fuzz_image_reader.XXXXXX";
    if (!mkdtemp(templ)) die("cannot make a temporary folder");
    return std::string(templ);
  }();
  const std::string path = dir + "/photo" + kExtensions[data[0] % kKinds];
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
    if (!out) die("cannot write the temporary file");
  }
  if (!declared_too_large(path)) {
    try {
      const cv::Mat m = feri::render::read_image_bgr8(path);
      if (m.empty() || m.type() != CV_8UC3) die("a decoded image that is not 8-bit BGR");
    } catch (const feri::render::ImageError& e) {
      if (std::string(e.what()).find(path) == std::string::npos) die("error that does not name the file");
    }
  }
  std::filesystem::remove(path);
  return 0;
}
