// feri track: a video of a real face to a FAP file (and, optionally, its dense edge curves
// as JSON and a debug overlay video). The tracking and encoding live in feri/track/.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "feri/track/track_faps.h"
#include "render/video.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"
#include "tools/input_file.h"
#include "tools/progress.h"

namespace feri::tools {
namespace {

struct TrackArgs {
  std::string video, output, neutral = "auto", curves, debug, name;
  int64_t max_frames = -1;
  int landmark_interval = TrackOptions{}.landmark_interval, batch = TrackOptions{}.batch;
  double flow_weight = TrackOptions{}.flow_weight, dlib_tolerance = TrackOptions{}.dlib_tolerance,
         pose_tolerance = TrackOptions{}.pose_tolerance;
  bool no_smooth = false, quiet = false, progress = false;
};

int64_t neutral_frame(const std::string& s) {
  if (s == "auto") return -1;
  try {
    size_t used = 0;
    const int64_t n = std::stoll(s, &used);
    if (used != s.size() || n < 0) throw std::invalid_argument("");
    return n;
  } catch (const std::exception&) {
    throw Failure("--neutral-frame: expected a frame number (0-based) or 'auto', got '" + s + "'", 2);
  }
}

int run_track(const TrackArgs& a) {
  TrackFapsOptions opt;
  opt.neutral = neutral_frame(a.neutral);
  if (a.video != "-" && !std::filesystem::exists(a.video)) throw Failure(a.video + ": no such file");
  // The overlay reads the video a second time: standard input is then copied once.
  std::optional<InputFile> spool;
  if (a.video == "-" && !a.debug.empty()) spool.emplace(a.video);
  const std::string video = spool ? spool->path() : a.video;

  // Everything that can be refused is checked before tracking starts.
  AtomicOutput fap_out(a.output);
  std::unique_ptr<AtomicOutput> curves_out, debug_out;
  if (!a.curves.empty()) curves_out = std::make_unique<AtomicOutput>(a.curves);
  // Frame sequences (png, exr) are renamed into place by their writer itself.
  if (!a.debug.empty() && !render::video_kind(a.debug).sequence) debug_out = std::make_unique<AtomicOutput>(a.debug);

  render::LandmarkDetector detector;
  opt.name = !a.name.empty() || a.video != "-" ? a.name : "stdin";
  opt.curves = a.curves;
  opt.curves_file = curves_out ? curves_out->file() : nullptr;
  opt.overlay = a.debug;
  opt.overlay_fd = debug_out ? debug_out->fd() : -1;
  TrackOptions& t = opt.track;
  t.landmark_interval = std::max(1, a.landmark_interval);
  t.smooth = !a.no_smooth;
  t.batch = std::max(1, a.batch);
  t.flow_weight = a.flow_weight;
  t.dlib_tolerance = a.dlib_tolerance;
  t.pose_tolerance = a.pose_tolerance;
  t.max_frames = a.max_frames;
  ProgressBar bar(a.progress || (!a.quiet && isatty(2)));
  t.progress = [&](int64_t done, int64_t total) { bar.update(done, total); };

  TrackedFaps r;
  try {
    fap::Sink faps = fap_writer(a.output, fap_out.file());
    r = track_faps(video, detector, faps, opt);
  } catch (const Failure& e) {
    bar.end();
    if (!spool) throw;
    throw Failure(spool->user_message(e.what()), e.code);
  } catch (const std::exception& e) {
    bar.end();
    if (!spool) throw;
    throw Failure(spool->user_message(e.what()));
  }
  bar.end();
  fap_out.commit();
  if (curves_out) curves_out->commit();
  if (debug_out) debug_out->commit();

  const Track& track = r.track;
  if (track.lost > 0)
    std::fprintf(stderr,
                 "feri: warning: %s: no face in %lld of %zu frames (%s); those frames are written with every FAP "
                 "masked out\n",
                 a.video.c_str(), static_cast<long long>(track.lost), track.frames.size(), ranges_text(r.lost).c_str());
  if (!a.quiet) {
    std::fprintf(stderr, "feri: %s: %zu frames at %s fps tracked in %.1f s (%.0f frames/s), %lld lost; neutral frame %lld%s\n",
                 a.video.c_str(), track.frames.size(), fap::format_rate(track.rate).c_str(), track.seconds,
                 double(track.frames.size()) / std::max(1e-9, track.seconds), static_cast<long long>(track.lost),
                 static_cast<long long>(r.encoded.neutral), opt.neutral < 0 ? " (auto)" : "");
  }
  return 0;
}

}  // namespace

Action setup_track(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  app.add_option("video", a->video, "Video of a real face (any file libav reads; '-' reads standard input)")->required();
  app.add_option("-o,--output", a->output, "FAP file to write (canonical .fap, or FBA when it ends in .fba; '-' for standard output)")->required();
  app.add_option("--neutral-frame", a->neutral,
                 "Frame (0-based) that defines the FAPU and the zero of every FAP, or 'auto': among the frames with a "
                 "mouth opening in their lowest quarter, the one with the smallest mouth opening plus "
                 "deviation of mouth width, brow height, eye opening and head pose from their medians")
      ->default_str("auto");
  app.add_option("--curves", a->curves, "Write the dense edge curves (and landmarks, pose) per frame as JSON");
  app.add_option("--debug", a->debug, "Write the video with landmarks and curves drawn (.mp4, .mkv, ...; with '-' as the video, standard input is copied once to be read twice)");
  app.add_option("--max-frames", a->max_frames, "Track only the first N frames");
  app.add_option("--landmark-interval", a->landmark_interval,
                 "Run dlib's shape predictor every N frames, Lucas-Kanade flow in between (default 1)");
  app.add_option("--batch", a->batch, "Frames whose shape predictions run in parallel (default 2; the same results as 1, frame by frame)");
  app.add_option("--flow-weight", a->flow_weight,
                 "Inner lip middles (where dlib leads): weight of the Lucas-Kanade landmark over dlib's "
                 "where the two agree (0..1, default 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--dlib-tolerance", a->dlib_tolerance,
                 "Elsewhere the flow leads: dlib corrects only what the two disagree by beyond this, in inter-ocular "
                 "distances (default " + std::to_string(TrackOptions{}.dlib_tolerance).substr(0, 4) + "; smaller follows dlib more closely)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--pose-tolerance", a->pose_tolerance,
                 "The same on the landmarks the head pose rests on (eye corners, nose bridge, columella; default " +
                     std::to_string(TrackOptions{}.pose_tolerance).substr(0, 4) +
                     "; on real video none keeps their flow's drift from reading as a nod; on a rendered face, " +
                     std::to_string(kRenderPoseTolerance).substr(0, 4) + ")")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--name", a->name, "Name in the FAP header (default: the video's file name; stdin for standard input)");
  app.add_flag("--no-smooth", a->no_smooth, "Do not smooth the landmarks (one-euro filter)");
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar and no summary");
  return [a] {
    try {
      return run_track(*a);
    } catch (const TrackError& e) {
      throw Failure(e.what());
    } catch (const render::VideoError& e) {
      throw Failure(e.what());
    }
  };
}

}  // namespace feri::tools
