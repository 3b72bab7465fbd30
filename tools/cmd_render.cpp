// feri render: a FAP file on one or more faces, into a video (or frame sequence).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "feri/wrinkle/wrinkle_layer.h"
#include "render/composite.h"
#include "render/default_face.h"
#include "render/deform.h"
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
  std::string feri;  // wrinkle model file or "default" (issue 6)
  double feri_sigma = 1.0;
};

// One face being animated: its model, photo, deformer and compositor.
struct Actor {
  render::FaceModel model;
  cv::Mat photo;
  std::unique_ptr<render::Deformer> deformer;
  std::unique_ptr<render::Compositor> compositor;
  cv::Rect crop;  // the part of its frame that goes to the output
  std::vector<cv::Point2f> deformed;
  cv::Mat frame;
};

cv::Size parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 2 || h < 2 ||
      w > 16384 || h > 16384)
    throw Failure("--size: expected WIDTHxHEIGHT such as 640x480, found '" + s + "'", 2);
  return {w, h};
}

// A face-centred crop: the detector's box grown to show the head, inside the photo, even-sized.
cv::Rect face_crop(const render::FaceModel& m, cv::Size image) {
  cv::Rect b = m.face_box;
  if (b.area() <= 0) return {0, 0, image.width, image.height};
  int side = int(std::max(b.width, b.height) * 2.2);
  cv::Point c(b.x + b.width / 2, b.y + b.height / 2 - b.height / 10);
  cv::Rect r(c.x - side / 2, c.y - side / 2, side, side);
  r &= cv::Rect(0, 0, image.width, image.height);
  r.width &= ~1;
  r.height &= ~1;
  return r;
}

int run_render(const RenderArgs& a) {
  // The FAP file first: a bad file fails before any model loads.
  fap::Source reader = open_fap(a.fap);
  const fap::Header header = reader.header();

  std::optional<render::LandmarkDetector> detector;
  auto get_detector = [&]() -> const render::LandmarkDetector& {
    if (!detector) detector.emplace();
    return *detector;
  };
  std::vector<render::FaceModel> models;
  for (const std::string& f : a.faces) {
    try {
      models.push_back(render::load_face_model(f));
    } catch (const std::exception& e) {
      throw Failure(e.what());
    }
  }
  for (const std::string& p : a.photos) {
    try {
      const PhotoInput in = read_photo_input(p, a.frame, get_detector());
      models.push_back(render::fit_face(in.bgr, in.photo, get_detector()));
    } catch (const std::exception& e) {
      throw Failure(e.what());
    }
  }
  if (models.empty()) models.push_back(render::default_face(get_detector));

  std::vector<Actor> actors(models.size());
  for (size_t i = 0; i < models.size(); ++i) {
    Actor& ac = actors[i];
    ac.model = std::move(models[i]);
    ac.photo = read_model_photo(ac.model.photo);
    if (ac.photo.cols != ac.model.photo.width || ac.photo.rows != ac.model.photo.height)
      throw Failure(ac.model.photo.path.string() + ": the photo is " + std::to_string(ac.photo.cols) + "x" +
                    std::to_string(ac.photo.rows) + " but its face model says " + std::to_string(ac.model.photo.width) +
                    "x" + std::to_string(ac.model.photo.height));
    ac.deformer = std::make_unique<render::Deformer>(ac.model);
    ac.compositor = std::make_unique<render::Compositor>(ac.model, ac.photo, a.threads);
    ac.crop = a.crop == "face" ? face_crop(ac.model, ac.photo.size()) : cv::Rect(0, 0, ac.photo.cols, ac.photo.rows);
  }
  if (!a.feri.empty()) {  // wrinkles: one model drives every face in sync
    std::shared_ptr<const WrinkleModel> wm;
    try { wm = wrinkle_model_option(a.feri, get_detector); } catch (const std::exception& e) { throw Failure(e.what()); }
    for (Actor& ac : actors) ac.compositor->add_source_layer(make_wrinkle_source_layer(wm, ac.model, {a.feri_sigma}));
  }
  // Side by side at the first face's height.
  const int height = actors[0].crop.height;
  std::vector<int> widths;
  int width = 0;
  for (const Actor& ac : actors) {
    widths.push_back(int(std::lround(double(ac.crop.width) * height / ac.crop.height)));
    width += widths.back();
  }
  cv::Size out_size = a.size.empty() ? cv::Size(width, height) : parse_size(a.size);

  render::VideoOptions vo;
  vo.rate = header.rate;
  vo.kind = a.kind;
  vo.crf = a.crf;
  vo.preset = a.preset;
  vo.audio = a.audio;
  const render::VideoKind& kind = render::video_kind(a.output, a.kind);
  const bool sequence = std::string(kind.name) == "png" || std::string(kind.name) == "exr";
  // Single files go into an AtomicOutput (named on success; "-" is standard output), frame
  // sequences are made atomic by the writer itself, file by file.
  std::unique_ptr<AtomicOutput> atomic;
  if (!sequence) {
    atomic = std::make_unique<AtomicOutput>(a.output);
    vo.fd = atomic->fd();
  }
  std::unique_ptr<render::VideoWriter> writer;
  try {
    writer = render::open_video(a.output, out_size, vo);
  } catch (const render::VideoError& e) {
    throw Failure(e.what());
  }

  fap::Resolver resolver(fap::parse_policy(a.policy));
  ProgressBar bar(a.progress || (!a.quiet && isatty(2)));
  std::vector<cv::Mat> sheet;
  bool warned_ignored = false;
  cv::Mat canvas(height, width, CV_8UC3), out;
  fap::Frame f;
  int64_t n = 0;
  while (reader.next(f)) {
    if (!warned_ignored)
      for (int k = 3; k <= fap::kNumFaps; ++k)
        if (f.has(k) && f.value(k) != 0 && render::Deformer::ignored(k)) {
          std::fprintf(stderr, "feri: warning: %s: FAP %d (%s) and the other tongue, ear, thrust and pupil FAPs are not shown\n",
                       reader.file().c_str(), k, fap::fap_info(k).name);
          warned_ignored = true;
          break;
        }
    const fap::Frame g = fap::expand_high_level(resolver.resolve(f));
    int x = 0;
    for (size_t i = 0; i < actors.size(); ++i) {
      Actor& ac = actors[i];
      ac.deformer->deform(g, ac.deformed);
      ac.compositor->render(ac.deformed, g, ac.frame);
      cv::Mat part = ac.frame(ac.crop);
      cv::Mat dst = canvas(cv::Rect(x, 0, widths[i], height));
      if (part.size() == dst.size())
        part.copyTo(dst);
      else
        cv::resize(part, dst, dst.size(), 0, 0, cv::INTER_AREA);
      x += widths[i];
    }
    if (canvas.size() == out_size)
      out = canvas;
    else
      cv::resize(canvas, out, out_size, 0, 0, cv::INTER_AREA);
    try {
      writer->write(out);
    } catch (const render::VideoError& e) {
      throw Failure(e.what());
    }
    if (!a.contact_sheet.empty() && n % a.contact_every == 0) sheet.push_back(out.clone());
    ++n;
    bar.update(n, header.declared);
  }
  bar.end();
  if (n == 0) throw Failure(a.fap + ": the FAP file has no frames: nothing to render");
  try {
    writer->finish();
  } catch (const render::VideoError& e) {
    throw Failure(e.what());
  }
  if (atomic) atomic->commit();

  if (!sheet.empty()) {
    // A grid of every Nth frame, at most 8 per row, each a quarter of the frame's width.
    const int cols = std::min<int>(8, int(sheet.size()));
    const int rows = int((sheet.size() + size_t(cols) - 1) / size_t(cols));
    const int tw = std::max(16, out_size.width / 3), th = std::max(16, out_size.height * tw / out_size.width);
    cv::Mat grid(rows * th, cols * tw, CV_8UC3, cv::Scalar(255, 255, 255));
    for (size_t i = 0; i < sheet.size(); ++i) {
      cv::Mat cell = grid(cv::Rect(int(i % size_t(cols)) * tw, int(i / size_t(cols)) * th, tw, th));
      cv::resize(sheet[i], cell, cell.size(), 0, 0, cv::INTER_AREA);
      cv::putText(cell, std::to_string(i * size_t(a.contact_every)), {4, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    }
    std::vector<uchar> png;
    cv::imencode(".png", grid, png);
    AtomicOutput so(a.contact_sheet);
    if (std::fwrite(png.data(), 1, png.size(), so.file()) != png.size()) throw Failure(a.contact_sheet + ": write failed");
    so.commit();
  }
  if (!a.quiet)
    std::fprintf(stderr, "feri: wrote %s: %lld frames, %dx%d, %s fps, %s\n", a.output.c_str(), static_cast<long long>(n),
                 out_size.width, out_size.height, fap::format_rate(header.rate).c_str(), kind.summary);
  return 0;
}

}  // namespace

Action setup_render(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  app.add_option("fap", a->fap, "FAP file to animate ('-' reads standard input)")->required();
  app.add_option("-o,--output", a->output, "Output: .mp4 (H.264), .mkv (FFV1, lossless), .png or .exr (frame sequence)")
      ->required();
  app.add_option("--face", a->faces, "Face model JSON from `feri fit` (repeat for several faces side by side)");
  app.add_option("--photo", a->photos, "A photo (or a video) to fit and animate (repeatable)");
  app.add_option("--frame", a->frame, "For a --photo that is a video: the frame (0-based) to fit, or 'auto' (default)");
  app.add_option("--policy", a->policy, "FAPs a frame does not transmit: hold (default), zero, interpolate")
      ->check(CLI::IsMember({"hold", "zero", "interpolate"}));
  app.add_option("--kind", a->kind, "Output kind when the extension does not say: h264, ffv1, png, exr");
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
