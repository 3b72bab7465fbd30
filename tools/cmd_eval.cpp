// feri eval: self-reenactment on held-out frames of a performer video
// (feri/wrinkle/evaluate.h): landmark distance, face-region SSIM, PSNR and L1, and the
// wrinkle model's effect on the wrinkle region's SSIM and PSNR.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <tuple>

#include "feri/wrinkle/evaluate.h"
#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "tools/eval_report.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/progress.h"
#include "tools/input_file.h"

namespace feri::tools {
namespace {

struct EvalArgs {
  std::string video, name, model, frames = "950:", images, table, plot, oracle;
  double sigma = WrinkleOptions{}.sigma;
  double pose_tolerance = EvalOptions{}.pose_tolerance;
  int every = 1, image_count = 4;
  bool quiet = false, progress = false, mean_only = false, neutral_pose = false;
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

// The model of the video: a file, or "default" for the performer it was trained on. A model of
// another performer would be compared with a face it never saw.
// The video's name as the model records it: --name, else the file's name (none for standard input).
std::string video_name(const EvalArgs& a) {
  if (!a.name.empty()) return a.name;
  return a.video == "-" ? "" : std::filesystem::path(a.video).filename().string();
}

std::shared_ptr<const WrinkleModel> video_model(const EvalArgs& a, const render::LandmarkDetector& detector) {
  const std::string name = video_name(a);
  std::shared_ptr<const WrinkleModel> m;
  try {
    m = wrinkle_model_option(a.model, [&]() -> const render::LandmarkDetector& { return detector; });
  } catch (const ModelError& e) {
    throw Failure(e.what());
  }
  if (name.empty() || m->info.source == "-") {
    std::fprintf(stderr, "feri: warning: %s: the video has no name to check against the model's (trained on %s): pass --name\n",
                 a.video.c_str(), m->info.source.c_str());
  } else if (m->info.source != name) {
    throw Failure(a.video + ": the wrinkle model " + a.model + " was trained on " + m->info.source +
                  ", not on this video; train one on it (feri train " + a.video + " -o model.feri)");
  }
  return m;
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> png;
  cv::imencode(".png", img, png);
  AtomicOutput out(path);
  if (std::fwrite(png.data(), 1, png.size(), out.file()) != png.size()) throw Failure(path + ": write failed");
  out.commit();
}

void print_row(const std::string& label, const FrameScore& f) {
  std::fprintf(stdout, "%8s %8.2f %9.4f %9.2f %8.2f %10.4f %10.4f %10.2f %10.2f\n", label.c_str(), f.landmarks, f.face_ssim,
               f.face_psnr, f.face_l1, f.ssim_geometry, f.ssim_wrinkles, f.psnr_geometry, f.psnr_wrinkles);
}

int run_eval(const EvalArgs& a) {
  if (a.model.empty())
    throw Failure(a.video + ": no wrinkle model: train one on this video (feri train " + a.video +
                  " -o model.feri) and pass --model model.feri", 2);
  EvalOptions o;
  std::tie(o.first, o.end) = parse_frames(a.frames);
  o.every = a.every;
  o.wrinkles.sigma = a.sigma;
  o.wrinkles.mean_only = a.mean_only;
  o.samples = a.image_count;
  o.pose = !a.neutral_pose;
  o.pose_tolerance = a.pose_tolerance;
  o.ratios = a.oracle == "real" ? EvalRatios::Real : a.oracle == "projected" ? EvalRatios::Projected : EvalRatios::Predicted;
  std::optional<render::LandmarkDetector> detector;
  try {
    detector.emplace();
  } catch (const std::exception& e) {
    throw Failure(e.what());
  }
  const InputFile video(a.video);
  const std::shared_ptr<const WrinkleModel> model = video_model(a, *detector);
  const bool show = a.progress || (!a.quiet && isatty(2));
  std::optional<ProgressBar> bar;
  if (show) {
    std::fprintf(stderr, "feri: tracking %s\n", a.video.c_str());
    bar.emplace(true);
    o.track_progress = [&](int64_t d, int64_t t) { bar->update(d, t); };
  }
  ProgressBar pb(false);
  o.on_start = [&] {
    if (bar) bar->end();
    std::fprintf(stdout, "%8s %8s %9s %9s %8s %10s %10s %10s %10s\n", "frame", "lm_%iod", "face_ssim", "face_psnr",
                 "face_l1", "ssim_geo", "ssim_feri", "psnr_geo", "psnr_feri");
    pb = ProgressBar(show);
  };
  o.progress = [&](int64_t d, int64_t t) { pb.update(d, t); };
  int images = 0;
  o.on_sample = [&](const FrameScore& f, const cv::Mat& real, const cv::Mat& geo, const cv::Mat& wr) {
    print_row(std::to_string(f.frame), f);
    if (!a.images.empty() && images < a.image_count) {
      cv::Mat side;
      cv::hconcat(std::vector<cv::Mat>{real, geo, wr}, side);
      write_png(a.images + "_" + std::to_string(f.frame) + ".png", side);
      ++images;
    }
  };
  Evaluation ev;
  try {
    ev = evaluate(video.path(), model, *detector, o);
  } catch (const Failure& e) {
    throw Failure(video.user_message(e.what()), e.code);
  } catch (const std::exception& e) {
    throw Failure(video.user_message(e.what()));
  }
  pb.end();
  const FrameScore& m = ev.mean;
  print_row("mean", m);
  if (!a.table.empty()) write_eval_table(a.table, ev);
  if (!a.plot.empty())
    write_png(a.plot, eval_plot(ev, (video_name(a).empty() ? "standard input" : video_name(a)) + " frames " + a.frames +
                                        " every " + std::to_string(a.every) + ": self-reenactment, model " + a.model));
  std::string regions;
  for (size_t r = 0; r < kNumLandmarkRegions; ++r) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s%s %.2f", r ? ", " : "", kLandmarkRegions[r].name, m.landmark_regions[r]);
    regions += buf;
  }
  std::fprintf(stdout, "self-reenactment: landmark distance %.2f%% of the inter-ocular distance (%s; %d of %d frames), "
               "face-region SSIM %.4f, PSNR %.2f dB, L1 %.2f\n",
               m.landmarks, regions.c_str(), ev.landmark_frames, ev.frames(), m.face_ssim, m.face_psnr, m.face_l1);
  std::fprintf(stdout,
               "wrinkle-region SSIM %s with wrinkles: %.4f -> %.4f (%+.4f), PSNR %.2f -> %.2f dB; %d of %d frames better; "
               "model %s (sigma %.2f)\n",
               m.ssim_wrinkles > m.ssim_geometry ? "rises" : "does not rise", m.ssim_geometry, m.ssim_wrinkles,
               m.ssim_wrinkles - m.ssim_geometry, m.psnr_geometry, m.psnr_wrinkles, ev.better, ev.frames(), a.model.c_str(),
               a.sigma);
  return 0;
}

}  // namespace

Action setup_eval(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  app.add_option("video", a->video, "Performer video the model was trained on ('-' reads standard input)")->required();
  app.add_option("--name", a->name, "The video's name, checked against the one the model records (default: the file's name; with '-', pass it to have the model checked)");
  app.add_option("--model", a->model, "Wrinkle model from `feri train` on this video, or default (franck.mp4's, `feri render --feri default`)");
  app.add_option("--frames", a->frames, "Held-out frames FIRST:END, END exclusive (default 950:)");
  app.add_option("--every", a->every, "Evaluate every Nth frame (default 1)")->check(CLI::Range(1, 100000));
  app.add_option("--feri-sigma", a->sigma, "Gaussian smoothing of the ratio image, canonical pixels (default 0.5)")
      ->check(CLI::Range(0.0, 50.0));
  app.add_option("--images", a->images, "Write side-by-side PNGs (real | geometry | wrinkles) as PREFIX_<frame>.png");
  app.add_option("--table", a->table, "Write every frame's scores and their means (TSV, or JSON when it ends in .json)");
  app.add_option("--plot", a->plot, "Write the scores over the frames as a PNG picture");
  app.add_option("--oracle", a->oracle, "Ablation: the wrinkled render gets the real frame's own FERI (real) or its projection on the model's components (projected) instead of the prediction")
      ->check(CLI::IsMember({"real", "projected"}));
  app.add_option("--pose-tolerance", a->pose_tolerance,
                 "The tracking's tolerance on the landmarks the head pose rests on (as feri track --pose-tolerance)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--neutral-pose", a->neutral_pose, "Render every frame in the neutral pose (no head rotation FAPs)");
  app.add_option("--image-count", a->image_count, "How many side-by-side images (default 4)")->check(CLI::Range(0, 1000));
  app.add_flag("--mean-only", a->mean_only, "Ablation: apply the mean FERI to every frame (no SVR prediction)");
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar");
  return [a] { return run_eval(*a); };
}

}  // namespace feri::tools
