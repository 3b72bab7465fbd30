// feri: a thin command line over the fap, render and feri libraries.
#include <cstdio>
#include <exception>

#include "fap/fap.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"

namespace feri::tools {
namespace {

// dav1d-style table: adding a command is one line here and one file in tools/.
const Command kCommands[] = {
    {"info", "Summarise a FAP file: rate, frames, duration, which FAPs move and their ranges", setup_info},
    {"dump", "Print every frame in the conformance dump format (one TSV line per frame)", setup_dump},
    {"check", "Validate a FAP file (exit 0 clean, 3 warnings, 1 refused, 2 cannot read)", setup_check},
    {"convert", "Rewrite a FAP file in another dialect, policy or frame rate", setup_convert},
    {"plot", "Draw FAP curves over time into a PNG picture", setup_plot},
    {"track", "Track a video of a real face and write its FAPs (.fap), edge curves and an overlay", setup_track},
    {"render", "Render a FAP file on one or more faces into a video (H.264, FFV1) or frames (PNG, EXR)", setup_render},
    {"train", "Learn the wrinkle model (FERI, Eigen FERI, SVR) from a performer video", setup_train},
    {"eval", "Compare renders with and without wrinkles to a performer video's held-out frames (SSIM, PSNR)", setup_eval},
    {"fit", "Fit the face mesh to a frontal neutral photo and write a face model (JSON)", setup_fit},
};

}  // namespace
}  // namespace feri::tools

int main(int argc, char** argv) {
  using namespace feri::tools;
  install_interrupt_cleanup();
  CLI::App app{"feri: MPEG-4 facial animation on real photos (FAP codec, renderer, tracker)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "feri 0.1.0");
  Action action;
  for (const Command& c : kCommands) {
    CLI::App* sub = app.add_subcommand(c.name, c.summary);
    Action a = c.setup(*sub);
    sub->callback([&action, a] { action = a; });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return action ? action() : 0;
  } catch (const Failure& e) {
    std::fprintf(stderr, "feri: error: %s\n", e.what());
    return e.code;
  } catch (const fap::ParseError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "feri: error: %s\n", e.what());
    return 1;
  }
}
