#include "tools/render_job.h"

#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "feri/wrinkle/wrinkle_layer.h"
#include "render/animation.h"
#include "render/video.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"
#include "tools/progress.h"

namespace feri::tools {
namespace {

cv::Size parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 2 || h < 2 ||
      w > 16384 || h > 16384)
    throw Failure("--size: expected WIDTHxHEIGHT such as 640x480, found '" + s + "'", 2);
  return {w, h};
}

void write_contact_sheet(const std::string& path, const std::vector<cv::Mat>& frames, int every) {
  std::vector<uchar> png;
  cv::imencode(".png", render::contact_sheet(frames, every), png);
  AtomicOutput so(path);
  if (std::fwrite(png.data(), 1, png.size(), so.file()) != png.size()) throw Failure(path + ": write failed");
  so.commit();
}

}  // namespace

void add_render_options(CLI::App& app, RenderArgs& a, bool command_line) {
  if (command_line) {
    app.add_option("fap", a.fap, "FAP file to animate ('-' reads standard input)")->required();
    app.add_option("-o,--output", a.output, "Output: .mp4 (H.264), .mkv (FFV1, lossless), .ts, .y4m, .png or .exr (frame sequence); '-' writes a streaming kind to standard output")
        ->required();
    app.add_option("--face", a.faces, "Face model JSON from `feri fit` (repeat for several faces side by side)");
    app.add_option("--photo", a.photos, "A photo (or a video; '-' reads standard input) to fit and animate (repeatable)");
  }
  app.add_option("--frame", a.frame, "For a --photo that is a video: the frame (0-based) to fit, or 'auto' (default)");
  app.add_option("--policy", a.policy,
                 "FAPs a frame does not transmit: " + choice_help(fap::policy_table()) + "; default hold")
      ->check(CLI::IsMember(choice_names(fap::policy_table())));
  std::string kinds;
  for (const std::string& k : choice_names(render::video_kinds())) kinds.append(kinds.empty() ? "" : ", ").append(k);
  app.add_option("--kind", a.kind, "Output kind when the extension does not say: " + kinds);
  app.add_option("--crf", a.crf, "H.264 constant rate factor (0 lossless .. 51)")->check(CLI::Range(0, 51));
  app.add_option("--preset", a.preset, "x264 preset (ultrafast .. placebo)");
  app.add_option("--audio", a.audio, "Sound file to mux as AAC");
  app.add_option("--size", a.size, "Scale the output to WIDTHxHEIGHT");
  app.add_option("--crop", a.crop, "face: a face-centred crop of each photo")->check(CLI::IsMember({"face"}));
  app.add_option("--contact-sheet", a.contact_sheet, "Also write every Nth frame in a grid to this PNG");
  app.add_option("--contact-every", a.contact_every, "N for --contact-sheet (default 10)")->check(CLI::Range(1, 100000));
  app.add_option("--threads", a.threads, "Warp threads (0: all cores)");
  app.add_option("--feri", a.feri, "Wrinkle model from `feri train`, or 'default' (franck.mp4, trained once and cached)");
  app.add_option("--feri-sigma", a.feri_sigma, "Gaussian smoothing of the wrinkle ratio image, canonical pixels (default 0.5)")
      ->check(CLI::Range(0.0, 50.0));
  if (command_line) {
    app.add_flag("--progress", a.progress, "Show the progress bar even when standard error is not a terminal");
    app.add_flag("-q,--quiet", a.quiet, "No progress bar and no summary");
  }
}

Rendered render_animation(const RenderArgs& a, fap::Source& reader, std::vector<render::FaceModel> faces,
                         const DetectorSource& detector, bool progress,
                         const std::function<void(const std::string&)>& warn) {
  render::AnimationOptions ao;
  ao.policy = fap::parse_policy(a.policy);
  ao.crop_faces = a.crop == "face";
  ao.size = a.size.empty() ? cv::Size() : parse_size(a.size);
  ao.threads = a.threads;
  ao.warn = warn;
  render::Animation animation(std::move(faces), ao);
  if (!a.feri.empty()) {  // wrinkles: one model drives every face in sync
    std::shared_ptr<const WrinkleModel> wm = wrinkle_model_option(a.feri, detector);
    animation.add_source_layers(
        [&](const render::FaceModel& face) { return make_wrinkle_source_layer(wm, face, {a.feri_sigma}); });
  }

  render::VideoOptions vo;
  vo.rate = reader.header().rate;
  vo.kind = a.kind;
  vo.crf = a.crf;
  vo.preset = a.preset;
  vo.audio = a.audio;
  vo.warn = warn;
  const render::VideoKind& kind = render::video_kind(a.output, a.kind);
  // Single files go into an AtomicOutput (named on success; "-" is standard output), frame
  // sequences are made atomic by the writer itself, file by file.
  std::unique_ptr<AtomicOutput> atomic;
  if (!kind.sequence) {
    atomic = std::make_unique<AtomicOutput>(a.output);
    vo.fd = atomic->fd();
  }
  std::unique_ptr<render::VideoWriter> writer = render::open_video(a.output, animation.size(), vo);

  ProgressBar bar(progress);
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
  return {n, animation.size().width, animation.size().height};
}

}  // namespace feri::tools
