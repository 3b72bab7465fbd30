// libFuzzer target for the .fap reader: any input must either parse or raise ParseError,
// in lenient and strict mode; what parses must survive a canonical write and read back
// as the same frames (numbers renumbered from 0 by the writer).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "fap/fap.h"

namespace {

[[noreturn]] void die(const char* what, size_t frame) {
  std::fprintf(stderr, "fuzz_fap_reader: %s (frame %zu)\n", what, frame);
  std::abort();
}

void check(std::string_view text, bool strict) {
  fap::ReadOptions o;
  o.strict = strict;
  o.on_warning = [](const fap::Diagnostic& d) {
    if (d.code.size() != 3 || d.code[0] != 'W') die("warning without a W code", 0);
  };
  fap::Stream s;
  try {
    s = fap::read_stream_from_memory(text, "fuzz.fap", o);
  } catch (const fap::ParseError& e) {
    const std::string& c = e.diagnostic().code;
    if (c.size() != 3 || (c[0] != 'E' && !(strict && c[0] == 'W'))) die("error with a bad code", 0);
    return;
  }
  // Canonical round trip. The writer renumbers from 0 and writes the exact rate.
  std::string out = fap::write_string(s);
  fap::ReadOptions quiet;
  quiet.on_warning = [](const fap::Diagnostic&) {};
  fap::Stream r;
  try {
    r = fap::read_stream_from_memory(out, "roundtrip.fap", quiet);
  } catch (const fap::ParseError& e) {
    std::fprintf(stderr, "%s\n--- written ---\n%.2000s\n", e.what(), out.c_str());
    die("canonical output does not read back", 0);
  }
  if (r.frames.size() != s.frames.size()) die("frame count changed in the round trip", r.frames.size());
  if (r.header.name != (s.header.name.empty() ? "untitled" : s.header.name)) die("name changed in the round trip", 0);
  if (!(r.header.rate == s.header.rate)) die("rate changed in the round trip", 0);
  if (r.header.declared != s.header.declared) die("declared count changed in the round trip", 0);
  for (size_t i = 0; i < s.frames.size(); ++i) {
    fap::Frame want = s.frames[i];
    want.number = int64_t(i);
    if (!(r.frames[i] == want)) die("frame differs after the round trip", i);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  check(text, false);
  check(text, true);
  return 0;
}
