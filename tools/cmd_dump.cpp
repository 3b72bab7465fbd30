// feri dump: the conformance dump format (../shared/conformance/README.md, spec/fap-format.md).
#include <charconv>
#include <cmath>
#include <cstdio>

#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {
namespace {

// Appends v as C's "%g" writes it. Whole numbers below 1e6 (what FAP files hold), which
// "%g" writes as plain integers, go through to_chars: snprintf costs far more per value.
void append_g(std::string& out, double v) {
  char num[32];
  const bool plain_integer = v > -1e6 && v < 1e6 && v == double(int(v)) && !(v == 0 && std::signbit(v));
  const char* end = plain_integer ? std::to_chars(num, num + sizeof num, int(v)).ptr
                                  : num + std::snprintf(num, sizeof num, "%g", v);
  out.append(num, size_t(end - num));
}

}  // namespace

Action setup_dump(CLI::App& app) {
  auto in = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("-");
  auto strict = std::make_shared<bool>(false);
  app.add_option("file", *in, "FAP file ('-' reads standard input)")->required();
  app.add_option("-o,--output", *out, "Write the dump here instead of standard output");
  app.add_flag("--strict", *strict, "Treat every tolerated deviation as an error");
  return [=] {
    fap::Source r = open_fap(*in, *strict);
    AtomicOutput o(*out);
    std::string buf;
    buf.reserve(1 << 20);
    const fap::Header& h = r.header();
    // The header line needs the frame count, so frames are buffered until the end... but
    // only as text, never as frames; the text is flushed to a temporary file meanwhile.
    std::FILE* body = std::tmpfile();
    if (!body) throw Failure("cannot create a temporary file");
    fap::Frame f;
    char num[32];
    while (r.next(f)) {
      auto e = std::to_chars(num, num + sizeof num, f.number).ptr;
      buf.append(num, e);
      for (int n = 1; n <= fap::kNumFaps; ++n) {
        buf += '\t';
        if (!f.has(n)) {
          buf += '-';
        } else if (n == fap::kViseme) {
          const fap::Viseme& v = f.viseme;
          buf += std::to_string(v.select1) + ":" + std::to_string(v.select2) + ":" + std::to_string(v.blend) + ":" +
                 std::to_string(v.def);
        } else if (n == fap::kExpression) {
          const fap::Expression& x = f.expression;
          buf += std::to_string(x.select1) + ":" + std::to_string(x.intensity1) + ":" + std::to_string(x.select2) + ":" +
                 std::to_string(x.intensity2) + ":" + std::to_string(x.init_face) + ":" + std::to_string(x.def);
        } else {
          append_g(buf, f.value(n));
        }
      }
      buf += '\n';
      if (buf.size() > (1 << 20) - 4096) {
        std::fwrite(buf.data(), 1, buf.size(), body);
        buf.clear();
      }
    }
    std::fwrite(buf.data(), 1, buf.size(), body);
    double rate = 0;
    std::from_chars(h.rate_text.data(), h.rate_text.data() + h.rate_text.size(), rate);
    std::fprintf(o.file(), "# version=%s fps=%g declared=%lld frames=%lld\n", h.version.c_str(), rate,
                 static_cast<long long>(h.declared), static_cast<long long>(r.frames_read()));
    std::rewind(body);
    char chunk[1 << 16];
    size_t n;
    while ((n = std::fread(chunk, 1, sizeof chunk, body)) > 0) std::fwrite(chunk, 1, n, o.file());
    std::fclose(body);
    o.commit();
    return 0;
  };
}

}  // namespace feri::tools
