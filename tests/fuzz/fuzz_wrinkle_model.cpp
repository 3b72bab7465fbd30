// libFuzzer target for the wrinkle model reader (feri/wrinkle/model_file.h: parse_model): any
// input must either parse or raise ModelError; what parses must serialise and parse back
// to the same bytes. Each input is tried a second time with its last 8 bytes replaced by
// the checksum of the rest, so that the mutations reach the header and the data instead of
// stopping at the checksum.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "feri/wrinkle/model_file.h"

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "fuzz_wrinkle_model: %s\n", what);
  std::abort();
}

void check(const std::string& bytes) {
  feri::WrinkleModel m;
  try {
    m = feri::parse_model(bytes, "fuzz.feri");
  } catch (const feri::ModelError& e) {
    if (std::strncmp(e.what(), "fuzz.feri: ", 11) != 0) die("error that does not name the file");
    return;
  }
  const std::string out = feri::serialise_model(m);
  try {
    if (feri::serialise_model(feri::parse_model(out, "roundtrip.feri")) != out) die("round trip changed the model");
  } catch (const feri::ModelError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    die("a serialised model does not read back");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  check(bytes);
  if (size >= 16) {
    const uint64_t sum = feri::model_checksum(std::string_view(bytes).substr(0, size - 8));
    std::memcpy(bytes.data() + size - 8, &sum, sizeof sum);
    check(bytes);
  }
  return 0;
}
