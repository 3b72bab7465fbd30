// feri check: validation with documented exit codes (spec/fap-format.md, "Exit codes").
#include <cstdio>

#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {

Action setup_check(CLI::App& app) {
  auto in = std::make_shared<std::string>();
  auto strict = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  app.add_option("file", *in, "FAP file ('-' reads standard input)")->required();
  app.add_flag("--strict", *strict, "Every tolerated deviation is an error");
  app.add_flag("-q,--quiet", *quiet, "Print nothing on success");
  app.footer("Exit codes: 0 valid, 3 valid with warnings (lenient mode), 1 refused, 2 cannot be read.");
  return [=] {
    try {
      fap::Source r = open_fap(*in, *strict);
      fap::Frame f;
      while (r.next(f)) {
      }
      if (!*quiet)
        std::printf("%s: %s: %lld frames at %s fps%s\n", r.file().c_str(), r.warnings() ? "valid with warnings" : "valid",
                    static_cast<long long>(r.frames_read()), fap::format_rate(r.header().rate).c_str(),
                    r.warnings() ? (" (" + std::to_string(r.warnings()) + " warnings)").c_str() : "");
      return r.warnings() ? 3 : 0;
    } catch (const fap::ParseError& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return e.diagnostic().code == "E00" ? 2 : 1;
    }
  };
}

}  // namespace feri::tools
