// libFuzzer target for the FBA decoder: any input either decodes or raises ParseError with
// an FBA code (E20..E28, E00 never from memory). What decodes is encoded again losslessly
// where the values allow it and must decode to the same frames.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fap/fap.h"

namespace {

[[noreturn]] void die(const char* what, size_t frame) {
  std::fprintf(stderr, "fuzz_fba_decoder: %s (frame %zu)\n", what, frame);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  fap::Stream s;
  try {
    s = fap::read_fba(bytes, "fuzz.fba");
  } catch (const fap::ParseError& e) {
    const std::string& c = e.diagnostic().code;
    if (c.size() != 3 || c[0] != 'E' || c[1] != '2') die("error with a bad code", 0);
    if (e.diagnostic().message.rfind("bit ", 0) != 0) die("error without the bit offset", 0);
    return 0;
  }
  for (size_t i = 0; i < s.frames.size(); ++i)
    for (int n = 3; n <= fap::kNumFaps; ++n)
      if (!std::isfinite(s.frames[i].value(n))) die("a non-finite value", i);
  // Lossless round trip, when the decoded values fit the ranges at fap_quant 0.
  fap::FbaOptions lossless;
  lossless.fap_quant = 0;
  std::string again;
  try {
    again = fap::write_fba(s, lossless);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fap::Stream r;
  try {
    r = fap::read_fba(again, "again.fba");
  } catch (const fap::ParseError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    die("the encoder's output does not decode", 0);
  }
  if (r.frames.size() != s.frames.size()) die("frame count changed in the round trip", r.frames.size());
  for (size_t i = 0; i < s.frames.size(); ++i)
    if (!(r.frames[i] == s.frames[i])) die("frame differs after the round trip", i);
  return 0;
}
