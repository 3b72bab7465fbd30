// One render as library code for `feri render` and `feri batch`: the options (one
// definition, so that a batch manifest's options are exactly render's) and the run.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri::tools {

struct RenderArgs {
  std::string fap, output, policy = "hold", preset = "medium", kind, audio, size, crop, contact_sheet, frame;
  std::vector<std::string> faces, photos;
  int crf = 18, contact_every = 10, threads = 0;
  bool quiet = false, progress = false;
  std::string feri;  // wrinkle model file or "default"
  double feri_sigma = WrinkleOptions{}.sigma;
};

// Every render option. command_line: also the FAP file, -o, --face, --photo, --progress and
// -q, which a batch manifest gives in its columns (or has no use for).
void add_render_options(CLI::App& app, RenderArgs& a, bool command_line);

using DetectorSource = std::function<const render::LandmarkDetector&()>;

struct Rendered {
  int64_t frames = 0;
  int width = 0, height = 0;
};

// Renders `reader` on `faces` into a.output (atomically) and the contact sheet. progress: the frame bar on stderr. warn: the animation's and
// the writer's warnings (default: stderr).
Rendered render_animation(const RenderArgs& a, fap::Source& reader, std::vector<render::FaceModel> faces,
                         const DetectorSource& detector, bool progress,
                         const std::function<void(const std::string&)>& warn = {});

}  // namespace feri::tools
