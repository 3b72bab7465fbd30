// feri render: a FAP file on one or more faces, into a video (or frame sequence).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>

#include "render/default_face.h"
#include "render/fit.h"
#include "render/video.h"
#include "tools/commands.h"
#include "tools/fap_input.h"
#include "tools/photo_input.h"
#include "tools/render_job.h"

namespace feri::tools {
namespace {

// The --face models, then the --photo fits; the default face when there are neither.
std::vector<render::FaceModel> faces(const RenderArgs& a, const DetectorSource& detector) {
  std::vector<render::FaceModel> models;
  for (const std::string& f : a.faces) models.push_back(render::load_face_model(f));
  for (const std::string& p : a.photos) {
    if (p == "-" && a.fap == "-") throw Failure("--photo -: standard input is already the FAP file", 2);
    const PhotoInput in = read_photo_input(p, a.frame, detector());
    models.push_back(render::fit_face(in.bgr, in.photo, detector()));
  }
  if (models.empty()) models.push_back(render::default_face(detector));
  return models;
}

int run_render(const RenderArgs& a) {
  // The FAP file first: a bad file fails before any model loads.
  fap::Source reader = open_fap(a.fap);
  std::optional<render::LandmarkDetector> detector;
  auto get_detector = [&]() -> const render::LandmarkDetector& {
    if (!detector) detector.emplace();
    return *detector;
  };
  const Rendered r = render_animation(a, reader, faces(a, get_detector), get_detector,
                                      a.progress || (!a.quiet && isatty(2)));
  if (!a.quiet)
    std::fprintf(stderr, "feri: wrote %s: %lld frames, %dx%d, %s fps, %s\n", a.output.c_str(),
                 static_cast<long long>(r.frames), r.width, r.height, fap::format_rate(reader.header().rate).c_str(),
                 render::video_kind(a.output, a.kind).summary);
  return 0;
}

}  // namespace

Action setup_render(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  add_render_options(app, *a, true);
  return [a] { return run_render(*a); };
}

}  // namespace feri::tools
