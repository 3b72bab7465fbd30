// feri: a thin command line over the fap, render and feri libraries.
//
// Two executables share this table. `feri` carries the FAP-file commands and starts in
// about a millisecond (it links no OpenCV, whose start-up alone costs tens); the commands
// that need images, video and models (OpenImageIO, libav, dlib, Ceres: hundreds of shared
// libraries that take most of a second to load), and plot, which draws with OpenCV, live
// in `feri-media` beside it, and `feri` hands those over with exec, arguments unchanged.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "fap/fap.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"

namespace feri::tools {
namespace {

#ifdef FERI_MEDIA_BINARY
#define LIGHT(f) nullptr
#define MEDIA(f) f
#else
#define LIGHT(f) f
#define MEDIA(f) nullptr
#endif

// dav1d-style table: adding a command is one line here and one file in tools/.
const Command kCommands[] = {
    {"info", "Summarise a FAP file: rate, frames, duration, which FAPs move and their ranges", LIGHT(setup_info)},
    {"dump", "Print every frame in the conformance dump format (one TSV line per frame)", LIGHT(setup_dump)},
    {"check", "Validate a FAP file (exit 0 clean, 3 warnings, 1 refused, 2 cannot read)", LIGHT(setup_check)},
    {"convert", "Rewrite a FAP file in another dialect, policy or frame rate", LIGHT(setup_convert)},
    {"plot", "Draw FAP curves over time into a PNG picture", MEDIA(setup_plot)},
    {"render", "Render a FAP file on one or more faces into a video (H.264, FFV1) or frames (PNG, EXR)", MEDIA(setup_render)},
    {"batch", "Render the jobs of a manifest (TSV or JSON Lines): checked up front, sharded, resumable; --slurm for a job array", MEDIA(setup_batch)},
    {"fit", "Fit the face mesh to a frontal neutral photo and write a face model (JSON)", MEDIA(setup_fit)},
    {"track", "Track a video of a real face and write its FAPs (.fap), edge curves and an overlay", MEDIA(setup_track)},
    {"train", "Learn the wrinkle model (FERI, Eigen FERI, SVR) from a performer video", MEDIA(setup_train)},
    {"eval", "Compare renders with and without wrinkles to a performer video's held-out frames (SSIM, PSNR)", MEDIA(setup_eval)},
};

// Runs the other executable of the pair (beside this one) with the same arguments.
[[noreturn]] void hand_over(char** argv) {
#ifdef FERI_MEDIA_BINARY
  const char* other = "feri";
#else
  const char* other = "feri-media";
#endif
  char self[PATH_MAX];
  ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  std::string path = other;
  if (n > 0) {
    self[n] = 0;
    std::string dir(self);
    path = dir.substr(0, dir.rfind('/') + 1) + other;
  }
  execv(path.c_str(), argv);
  std::fprintf(stderr, "feri: error: cannot run %s (it is built beside feri): %s\n", path.c_str(), std::strerror(errno));
  std::exit(2);
}

}  // namespace
}  // namespace feri::tools

int main(int argc, char** argv) {
  using namespace feri::tools;
  if (argc > 1)
    for (const Command& c : kCommands)
      if (std::strcmp(argv[1], c.name) == 0 && !c.setup) hand_over(argv);
  install_interrupt_cleanup();
  CLI::App app{"feri: MPEG-4 facial animation on real photos (FAP codec, renderer, tracker)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "feri 0.1.0");
  Action action;
  for (const Command& c : kCommands) {
    CLI::App* sub = app.add_subcommand(c.name, c.summary);
    if (!c.setup) continue;  // listed in --help; run by the other executable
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
