// feri eval: on held-out frames of a performer video, render the performer's neutral frame
// with the tracked FAPs with and without the wrinkle model, and compare both with the real
// frame (stabilised to the neutral pose) in the wrinkle region: SSIM and PSNR.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "feri/track/encode.h"
#include "feri/track/track.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/evaluate.h"
#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/composite.h"
#include "render/deform.h"
#include "render/fit.h"
#include "render/video.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/progress.h"

namespace feri::tools {
namespace {

struct EvalArgs {
  std::string video, model, frames = "950:", images;
  double sigma = 1.0;
  int every = 1, image_count = 4;
  bool quiet = false, progress = false, mean_only = false;
};

std::pair<int64_t, int64_t> parse_frames(const std::string& s) {
  const size_t c = s.find(':');
  char* e = nullptr;
  if (c != std::string::npos) {
    const std::string a = s.substr(0, c), b = s.substr(c + 1);
    const long long first = a.empty() ? 0 : std::strtoll(a.c_str(), &e, 10);
    if (a.empty() || *e == 0) {
      const long long end = b.empty() ? -1 : std::strtoll(b.c_str(), &e, 10);
      if ((b.empty() || *e == 0) && first >= 0 && (end < 0 || end > first)) return {first, end};
    }
  }
  throw Failure("--frames: expected FIRST:END such as 950: or 950:2000 (END exclusive), found '" + s + "'", 2);
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> png;
  cv::imencode(".png", img, png);
  AtomicOutput out(path);
  if (std::fwrite(png.data(), 1, png.size(), out.file()) != png.size()) throw Failure(path + ": write failed");
  out.commit();
}

int run_eval(const EvalArgs& a) {
  const auto [first, end_arg] = parse_frames(a.frames);
  std::shared_ptr<const WrinkleModel> model;
  try {
    model = std::make_shared<const WrinkleModel>(load_model(a.model));
  } catch (const ModelError& e) {
    throw Failure(e.what());
  }
  const bool show = a.progress || (!a.quiet && isatty(2));
  render::LandmarkDetector detector;
  TrackOptions to;
  to.max_frames = end_arg;
  std::optional<ProgressBar> bar;
  if (show) {
    std::fprintf(stderr, "feri: tracking %s\n", a.video.c_str());
    bar.emplace(true);
    to.progress = [&](int64_t d, int64_t t) { bar->update(d, t); };
  }
  Track track;
  Encoded enc;
  try {
    track = track_video(a.video, detector, to);
    const int64_t neutral = model->info.reference_frame < int64_t(track.frames.size()) ? model->info.reference_frame : -1;
    enc = encode_track(track, neutral);
  } catch (const std::exception& e) {
    throw Failure(e.what());
  }
  if (bar) bar->end();
  const int64_t end = end_arg < 0 ? int64_t(track.frames.size()) : std::min<int64_t>(end_arg, int64_t(track.frames.size()));
  if (first >= end) throw Failure(a.video + ": no frames in " + a.frames + " (the video has " + std::to_string(track.frames.size()) + ")");

  // The performer's neutral frame as the face to animate.
  cv::Mat ref, img;
  {
    render::VideoReader vr(a.video);
    for (int64_t i = 0; i <= enc.neutral && vr.read(img); ++i)
      if (i == enc.neutral) ref = img.clone();
  }
  if (ref.empty()) throw Failure(a.video + ": cannot decode the neutral frame");
  render::Photo photo;
  photo.path = a.video;
  photo.width = ref.cols;
  photo.height = ref.rows;
  render::FaceModel face;
  try {
    face = render::fit_face(ref, photo, detector);
  } catch (const std::exception& e) {
    throw Failure(e.what());
  }
  face.fapu = enc.fapu;
  render::Deformer deformer(face);
  render::Compositor comp(face, ref, 0);
  WrinkleOptions wo;
  wo.sigma = a.sigma;
  wo.mean_only = a.mean_only;
  render::Compositor wrinkled(face, ref, 0);  // the same render with the wrinkles, as `feri render` draws them
  wrinkled.add_source_layer(make_wrinkle_source_layer(model, face, wo));

  const std::vector<cv::Point2f>& nlm = track.frames[size_t(enc.neutral)].landmarks;
  fap::Resolver resolver(fap::Policy::Zero);
  std::vector<cv::Point2f> d;
  cv::Mat geo, wr, real, g0, g1, g2, w;
  double s_geo = 0, s_wr = 0, p_geo = 0, p_wr = 0;
  int n = 0, better = 0;
  const int64_t total = (end - first + a.every - 1) / a.every;
  const int64_t image_step = std::max<int64_t>(1, total / std::max(1, a.image_count));
  std::fprintf(stdout, "%8s %10s %10s %10s %10s\n", "frame", "ssim_geo", "ssim_feri", "psnr_geo", "psnr_feri");
  render::VideoReader vr(a.video);
  ProgressBar pb(show);
  int images = 0;
  for (int64_t i = 0; i < end && vr.read(img); ++i) {
    if (i < first || (i - first) % a.every) continue;
    const TrackedFrame& tf = track.frames[size_t(i)];
    if (!tf.found || enc.frames[size_t(i)].mask.none()) continue;
    fap::Frame g = fap::expand_high_level(resolver.resolve(enc.frames[size_t(i)]));
    for (int k : {48, 49, 50}) g.v[size_t(k - 1)] = 0;  // compared in the neutral pose
    const Similarity s = fit_similarity(tf.landmarks, nlm, rigid_landmarks());
    const cv::Matx23d m(s.a, -s.b, s.tx, s.b, s.a, s.ty);
    cv::warpAffine(img, real, cv::Mat(m), img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    deformer.deform(g, d);
    comp.render(d, g, geo);
    wrinkled.render(d, g, wr);
    wrinkle_mask(mesh_curves(face.mesh, d), img.size(), {0, 0, img.cols, img.rows}, w);
    if (cv::countNonZero(w) == 0) continue;
    cv::cvtColor(real, g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(geo, g1, cv::COLOR_BGR2GRAY);
    cv::cvtColor(wr, g2, cv::COLOR_BGR2GRAY);
    const double sg = masked_ssim(g0, g1, w), sw = masked_ssim(g0, g2, w);
    const double pg = masked_psnr(g0, g1, w), pw = masked_psnr(g0, g2, w);
    s_geo += sg;
    s_wr += sw;
    p_geo += pg;
    p_wr += pw;
    better += sw > sg;
    if (n % image_step == 0) {
      std::fprintf(stdout, "%8lld %10.4f %10.4f %10.2f %10.2f\n", static_cast<long long>(i), sg, sw, pg, pw);
      if (!a.images.empty() && images < a.image_count) {
        cv::Mat side;
        cv::hconcat(std::vector<cv::Mat>{real, geo, wr}, side);
        write_png(a.images + "_" + std::to_string(i) + ".png", side);
        ++images;
      }
    }
    ++n;
    pb.update(i + 1 - first, end - first);
  }
  pb.end();
  if (n == 0) throw Failure(a.video + ": no evaluable frames (no face tracked) in " + a.frames);
  std::fprintf(stdout, "%8s %10.4f %10.4f %10.2f %10.2f\n", "mean", s_geo / n, s_wr / n, p_geo / n, p_wr / n);
  std::fprintf(stdout,
               "wrinkle-region SSIM %s with wrinkles: %.4f -> %.4f (%+.4f), PSNR %.2f -> %.2f dB; %d of %d frames better; "
               "model %s (sigma %.2f)\n",
               s_wr > s_geo ? "rises" : "does not rise", s_geo / n, s_wr / n, (s_wr - s_geo) / n, p_geo / n, p_wr / n,
               better, n, a.model.c_str(), a.sigma);
  return 0;
}

}  // namespace

Action setup_eval(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  app.add_option("video", a->video, "Performer video the model was trained on")->required();
  app.add_option("--model", a->model, "Wrinkle model from `feri train`")->required();
  app.add_option("--frames", a->frames, "Held-out frames FIRST:END, END exclusive (default 950:)");
  app.add_option("--every", a->every, "Evaluate every Nth frame (default 1)")->check(CLI::Range(1, 100000));
  app.add_option("--feri-sigma", a->sigma, "Gaussian smoothing of the ratio image, canonical pixels (default 1)")
      ->check(CLI::Range(0.0, 50.0));
  app.add_option("--images", a->images, "Write side-by-side PNGs (real | geometry | wrinkles) as PREFIX_<frame>.png");
  app.add_option("--image-count", a->image_count, "How many side-by-side images (default 4)")->check(CLI::Range(0, 1000));
  app.add_flag("--mean-only", a->mean_only, "Ablation: apply the mean FERI to every frame (no SVR prediction)");
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar");
  return [a] { return run_eval(*a); };
}

}  // namespace feri::tools
