// libFuzzer target for the face model reader (render/face_model.h: face_model_from_json,
// without the photo check): any input must either parse or raise FaceModelError naming the
// file; what parses must write and read back to the same text.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "render/face_model.h"

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "fuzz_face_model: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::filesystem::path path = "fuzz/face.json";
  feri::render::FaceModel m;
  try {
    m = feri::render::face_model_from_json(text, path, false);
  } catch (const feri::render::FaceModelError& e) {
    if (std::string(e.what()).find(path.string()) == std::string::npos) die("error that does not name the file");
    return 0;
  }
  const std::string out = feri::render::face_model_to_json(m, path);
  try {
    if (feri::render::face_model_to_json(feri::render::face_model_from_json(out, path, false), path) != out)
      die("round trip changed the model");
  } catch (const feri::render::FaceModelError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    die("a written face model does not read back");
  }
  return 0;
}
