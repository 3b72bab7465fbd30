// libFuzzer target for the batch manifest (feri/batch/manifest.h, `feri batch`): any text
// must parse into jobs and errors without throwing; every error names a line of the text,
// every job has its FAP file and output, and rows count the jobs in line order.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "feri/batch/manifest.h"

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "fuzz_batch_manifest: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  int lines = 0;
  for (size_t i = 0; i < text.size(); ++i) lines += text[i] == '\n' || i + 1 == text.size();
  feri::batch::Manifest m;
  try {
    m = feri::batch::parse_manifest(text);
  } catch (...) {
    die("parse_manifest threw: every problem must be an error with its line");
  }
  int previous_line = 0;
  for (const feri::batch::ManifestError& e : m.errors) {
    if (e.line < previous_line || e.line > lines) die("an error's line is out of order or past the text");
    if (e.message.empty()) die("an error without a message");
    previous_line = e.line;
  }
  if (m.jobs.empty() && m.errors.empty() && text.find('\t') == std::string::npos &&
      text.find("fap") == std::string::npos)
    die("neither jobs nor errors from a text with no header");
  previous_line = 0;
  for (size_t i = 0; i < m.jobs.size(); ++i) {
    const feri::batch::Job& j = m.jobs[i];
    if (j.row != int(i)) die("rows do not count the jobs");
    if (j.line <= previous_line || j.line > lines) die("jobs out of line order");
    if (j.fap.empty() || j.output.empty()) die("a job without its FAP file or output");
    for (const std::string& f : j.faces)
      if (f.empty()) die("an empty face");
    previous_line = j.line;
  }
  if (!m.errors.empty() && feri::batch::format_errors("m.tsv", m.errors).find("m.tsv") != 0)
    die("formatted errors do not start with the file");
  return 0;
}
