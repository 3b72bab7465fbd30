// feri render: a FAP file on one or more faces, into a video (or frame sequence).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <optional>

#include "feri/wrinkle/wrinkle_layer.h"
#include "render/animation.h"
#include "render/default_face.h"
#include "render/fit.h"
#include "render/video.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"
#include "tools/photo_input.h"
#include "tools/progress.h"

namespace feri::tools {
namespace {

struct RenderArgs {
  std::string fap, output, policy = "hold", preset = "medium", kind, audio, size, crop, contact_sheet, frame;
  std::vector<std::string> faces, photos;
  int crf = 18, contact_every = 10, threads = 0;
  bool quiet = false, progress = false;
  std::string feri;  // wrinkle model file or "default"
  double feri_sigma = 1.0;
};

cv::Size parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 2 || h < 2 ||
      w > 16384 || h > 16384)
    throw Failure("--size: expected WIDTHxHEIGHT such as 640x480, found '" + s + "'", 2);
  return {w, h};
}

// The --face models, then the --photo fits; the default face when there are neither.
std::vector<render::FaceModel> faces(const RenderArgs& a,
                                     const std::function<const render::LandmarkDetector&()>& detector) {
  std::vector<render::FaceModel> models;
  for (const std::string& f : a.faces) models.push_back(render::load_face_model(f));
  for (const std::string& p : a.photos) {
    const PhotoInput in = read_photo_input(p, a.frame, detector());
    models.push_back(render::fit_face(in.bgr, in.photo, detector()));
  }
  if (models.empty()) models.push_back(render::default_face(detector));
  return models;
}

void write_contact_sheet(const std::string& path, const std::vector<cv::Mat>& frames, int every) {
  std::vector<uchar> png;
  cv::imencode(".png", render::contact_sheet(frames, every), png);
  AtomicOutput so(path);
  if (std::fwrite(png.data(), 1, png.size(), so.file()) != png.size()) throw Failure(path + ": write failed");
  so.commit();
}

int run_render(const RenderArgs& a) {
  // The FAP file first: a bad file fails before any model loads.
  fap::Source reader = open_fap(a.fap);
  std::optional<render::LandmarkDetector> detector;
  auto get_detector = [&]() -> const render::LandmarkDetector& {
    if (!detector) detector.emplace();
    return *detector;
  };
  render::AnimationOptions ao;
  ao.policy = fap::parse_policy(a.policy);
  ao.crop_faces = a.crop == "face";
  ao.size = a.size.empty() ? cv::Size() : parse_size(a.size);
  ao.threads = a.threads;
  render::Animation animation(faces(a, get_detector), ao);
  if (!a.feri.empty()) {  // wrinkles: one model drives every face in sync
    std::shared_ptr<const WrinkleModel> wm = wrinkle_model_option(a.feri, get_detector);
    animation.add_source_layers(
        [&](const render::FaceModel& face) { return make_wrinkle_source_layer(wm, face, {a.feri_sigma}); });
  }

  render::VideoOptions vo;
  vo.rate = reader.header().rate;
  vo.kind = a.kind;
  vo.crf = a.crf;
  vo.preset = a.preset;
  vo.audio = a.audio;
  const render::VideoKind& kind = render::video_kind(a.output, a.kind);
  // Single files go into an AtomicOutput (named on success; "-" is standard output), frame
  // sequences are made atomic by the writer itself, file by file.
  std::unique_ptr<AtomicOutput> atomic;
  if (!kind.sequence) {
    atomic = std::make_unique<AtomicOutput>(a.output);
    vo.fd = atomic->fd();
  }
  std::unique_ptr<render::VideoWriter> writer = render::open_video(a.output, animation.size(), vo);

  ProgressBar bar(a.progress || (!a.quiet && isatty(2)));
  std::vector<cv::Mat> sheet;
  const int64_t n = animation.run(reader, *writer, [&](int64_t i, const cv::Mat& picture) {
    if (!a.contact_sheet.empty() && i % a.contact_every == 0) sheet.push_back(picture.clone());
    bar.update(i + 1, reader.header().declared);
  });
  bar.end();
  if (n == 0) throw Failure(a.fap + ": the FAP file has no frames: nothing to render");
  writer->finish();
  if (atomic) atomic->commit();
  if (!sheet.empty()) write_contact_sheet(a.contact_sheet, sheet, a.contact_every);
  if (!a.quiet)
    std::fprintf(stderr, "feri: wrote %s: %lld frames, %dx%d, %s fps, %s\n", a.output.c_str(), static_cast<long long>(n),
                 animation.size().width, animation.size().height, fap::format_rate(reader.header().rate).c_str(),
                 kind.summary);
  return 0;
}

}  // namespace

Action setup_render(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  app.add_option("fap", a->fap, "FAP file to animate ('-' reads standard input)")->required();
  app.add_option("-o,--output", a->output, "Output: .mp4 (H.264), .mkv (FFV1, lossless), .ts, .y4m, .png or .exr (frame sequence); '-' writes a streaming kind to standard output")
      ->required();
  app.add_option("--face", a->faces, "Face model JSON from `feri fit` (repeat for several faces side by side)");
  app.add_option("--photo", a->photos, "A photo (or a video) to fit and animate (repeatable)");
  app.add_option("--frame", a->frame, "For a --photo that is a video: the frame (0-based) to fit, or 'auto' (default)");
  app.add_option("--policy", a->policy,
                 "FAPs a frame does not transmit: " + choice_help(fap::policy_table()) + "; default hold")
      ->check(CLI::IsMember(choice_names(fap::policy_table())));
  std::string kinds;
  for (const std::string& k : choice_names(render::video_kinds())) kinds.append(kinds.empty() ? "" : ", ").append(k);
  app.add_option("--kind", a->kind, "Output kind when the extension does not say: " + kinds);
  app.add_option("--crf", a->crf, "H.264 constant rate factor (0 lossless .. 51)")->check(CLI::Range(0, 51));
  app.add_option("--preset", a->preset, "x264 preset (ultrafast .. placebo)");
  app.add_option("--audio", a->audio, "Sound file to mux as AAC");
  app.add_option("--size", a->size, "Scale the output to WIDTHxHEIGHT");
  app.add_option("--crop", a->crop, "face: a face-centred crop of each photo")->check(CLI::IsMember({"face"}));
  app.add_option("--contact-sheet", a->contact_sheet, "Also write every Nth frame in a grid to this PNG");
  app.add_option("--contact-every", a->contact_every, "N for --contact-sheet (default 10)")->check(CLI::Range(1, 100000));
  app.add_option("--threads", a->threads, "Warp threads (0: all cores)");
  app.add_option("--feri", a->feri, "Wrinkle model from `feri train`, or 'default' (franck.mp4, trained once and cached)");
  app.add_option("--feri-sigma", a->feri_sigma, "Gaussian smoothing of the wrinkle ratio image, canonical pixels (default 1)")
      ->check(CLI::Range(0.0, 50.0));
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar and no summary");
  return [a] { return run_render(*a); };
}

}  // namespace feri::tools
