// feri train: learn the wrinkle model (FERI, Eigen FERI, SVR) from a performer video.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <optional>

#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/train_video.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/progress.h"
#include "tools/input_file.h"

namespace feri::tools {
namespace {

struct TrainArgs {
  std::string video, name, fap, frames = "0:950", output;
  int64_t neutral = -1;
  int components = 23, folds = 3;
  double variance = 0;
  std::string align = "render";
  bool neutral_pose = false, no_eri = false, quiet = false, progress = false;
};

// "A:B", "A:" (to the end) or ":B".
std::pair<int64_t, int64_t> parse_range(const std::string& s) {
  const size_t c = s.find(':');
  try {
    if (c == std::string::npos) throw std::invalid_argument(s);
    const std::string a = s.substr(0, c), b = s.substr(c + 1);
    size_t used = 0;
    const int64_t first = a.empty() ? 0 : std::stoll(a, &used);
    if (!a.empty() && used != a.size()) throw std::invalid_argument(s);
    const int64_t end = b.empty() ? -1 : std::stoll(b, &used);
    if (!b.empty() && used != b.size()) throw std::invalid_argument(s);
    if (first < 0 || (end >= 0 && end <= first)) throw std::invalid_argument(s);
    return {first, end};
  } catch (const std::exception&) {
    throw Failure("--frames: expected FIRST:END such as 0:950 or 950: (END exclusive), found '" + s + "'", 2);
  }
}

int run_train(const TrainArgs& a) {
  VideoTrainOptions o;
  std::tie(o.first, o.end) = parse_range(a.frames);
  const InputFile video(a.video);
  o.source = !a.name.empty() ? a.name : video.from_stdin() ? "-" : "";
  o.fap_file = a.fap;
  o.neutral = a.neutral;
  o.train.pca.components = a.components;
  o.train.pca.variance = a.variance;
  o.train.svr.folds = a.folds;
  o.train.eri_baseline = !a.no_eri;
  o.train.ratio.align = a.align == "curves";
  o.train.render_mesh = a.align == "render";
  o.pose = !a.neutral_pose;
  const bool show = a.progress || (!a.quiet && isatty(2));
  std::string stage;
  std::optional<ProgressBar> bar;
  o.progress = [&](const char* s, int64_t d, int64_t t) {
    if (!show) return;
    if (stage != s) {
      if (bar) bar->end();
      stage = s;
      std::fprintf(stderr, "feri: %s\n", s == std::string("track") ? "tracking" : s == std::string("extract") ? "extracting ratio images" : "SVR per component (cross-validated)");
      bar.emplace(true);
    }
    bar->update(d, t);
  };
  VideoTrainResult r;
  try {
    render::LandmarkDetector detector;
    r = train_from_video(video.path(), detector, o);
  } catch (const Failure& e) {
    throw Failure(video.user_message(e.what()), e.code);
  } catch (const std::exception& e) {
    throw Failure(video.user_message(e.what()));
  }
  if (bar) bar->end();
  const std::string bytes = serialise_model(r.model);
  AtomicOutput out(a.output);
  if (std::fwrite(bytes.data(), 1, bytes.size(), out.file()) != bytes.size()) throw Failure(a.output + ": write failed");
  out.commit();
  if (!a.quiet) {
    const WrinkleModelInfo& i = r.model.info;
    std::fprintf(stderr,
                 "feri: wrote %s: %d frames of %s [%lld, %lld), reference frame %lld, %d components (%.1f%% of the variance)\n"
                 "  PCA reconstruction RMS at %d components: FERI %.5f, rigid ERI %.5f\n"
                 "  SVR cross-validated RMS %.4f (%.3f of the coefficient deviation)\n"
                 "  tracking %.1f s, training after tracking %.1f s\n",
                 a.output.c_str(), i.frames, i.source.c_str(), static_cast<long long>(i.first_frame),
                 static_cast<long long>(i.end_frame), static_cast<long long>(i.reference_frame), i.components,
                 100 * i.explained, i.components, i.pca_rmse_feri, i.pca_rmse_eri, i.cv_rmse, i.cv_relative,
                 r.track_seconds, r.train_seconds);
  }
  return 0;
}

}  // namespace

Action setup_train(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  app.add_option("video", a->video, "Performer video (e.g. franck.mp4; '-' reads standard input)")->required();
  app.add_option("--name", a->name, "The video's name recorded in the model, which `feri eval` checks (default: the file's name; '-' for standard input)");
  app.add_option("-o,--output", a->output, "Model file to write (.feri, spec/feri-model.md)")->required();
  app.add_option("--fap", a->fap, "The video's FAPs (from `feri track`); default: track the video");
  app.add_option("--frames", a->frames, "Training frames FIRST:END, END exclusive (default 0:950)");
  app.add_option("--neutral", a->neutral, "Reference (neutral) frame (default: the tracker's choice; with --fap, the file's frame whose FAPs are nearest zero, "
                 "which is the neutral frame of a file from `feri track`)");
  app.add_option("--components", a->components, "Eigen FERI components (default 23)")->check(CLI::Range(1, 1000));
  app.add_option("--variance", a->variance, "Instead: the fewest components explaining this fraction (0..1)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--folds", a->folds, "Cross-validation folds for the SVR hyper-parameters (default 3)")->check(CLI::Range(2, 20));
  app.add_flag("--neutral-pose", a->neutral_pose, "With --align render: the renders in the neutral pose (for `feri eval --neutral-pose`)");
  app.add_flag("--no-eri", a->no_eri, "Skip the rigid ERI baseline comparison");
  app.add_option("--align", a->align, "How a frame's skin is matched to the neutral frame's: render (default: through the render of its FAPs, the frame aligned to it by the rigid landmarks, so that the model also learns the texture's shift the deformation misses), curves (the seven curves, refined by a smooth optical flow) or none (pose only)")
      ->check(CLI::IsMember({"render", "curves", "none"}));
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar and no summary");
  return [a] { return run_train(*a); };
}

}  // namespace feri::tools
