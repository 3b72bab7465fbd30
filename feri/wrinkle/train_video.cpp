#include "feri/wrinkle/train_video.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>

#include "feri/track/head_pose.h"
#include "feri/track/track.h"
#include "feri/wrinkle/evaluate.h"
#include "feri/wrinkle/performer.h"
#include "feri/wrinkle/model_file.h"
#include "render/data_paths.h"
#include "render/composite.h"
#include "render/deform.h"
#include "render/video.h"

namespace feri {
namespace {

std::vector<cv::Point2f> vertices_of(const render::Mesh& m) {
  std::vector<cv::Point2f> v;
  for (const auto& mv : m.vertices) v.push_back(mv.p);
  return v;
}

fap::Frame pose_free(fap::Frame g) {
  const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);
  for (int k = head.first; k <= head.last; ++k) g.v[size_t(k - 1)] = 0;
  return g;
}

}  // namespace

VideoTrainResult train_from_video(const std::string& video, const render::LandmarkDetector& detector,
                                  const VideoTrainOptions& o) {
  using clock = std::chrono::steady_clock;
  VideoTrainResult res;
  PerformerOptions po;
  po.max_frames = o.end < 0 ? -1 : o.end;
  po.fap_file = o.fap_file;
  po.neutral = o.neutral;
  if (o.progress) po.track_progress = [&](int64_t d, int64_t t) { o.progress("track", d, t); };
  Performer perf = open_performer(video, detector, po);
  res.track_seconds = perf.track_seconds;
  const auto t1 = clock::now();
  const std::vector<fap::Frame>& faps = perf.faps;
  const int64_t end = o.end < 0 ? int64_t(faps.size()) : std::min<int64_t>(o.end, int64_t(faps.size()));
  if (o.first < 0 || o.first >= end)
    throw std::runtime_error(video + ": no training frames in " + std::to_string(o.first) + ":" + std::to_string(end) +
                             " (the video or FAP file has " + std::to_string(faps.size()) + " frames)");
  if (perf.neutral >= int64_t(faps.size())) throw std::runtime_error(video + ": the neutral frame is past the end");
  fit_reference(perf, detector);
  const int64_t neutral = perf.neutral;
  const std::optional<Track>& track = perf.track;
  const render::FaceModel& face = perf.face;
  const render::Deformer deformer(face);
  const std::vector<cv::Point2f> rest = vertices_of(face.mesh);
  const CurvePoints ref_curves = track ? track->frames[size_t(neutral)].curves : mesh_curves(face.mesh, rest);
  WrinkleTrainer trainer(perf.reference, ref_curves, face.mesh, o.train);

  render::VideoReader vr(video);
  fap::Resolver resolver(fap::Policy::Zero);
  render::Compositor comp(face, perf.reference, 0);
  cv::Mat img, render;
  std::vector<cv::Point2f> mesh;
  for (int64_t i = 0; i < end && vr.read(img); ++i) {
    if (i < o.first) continue;
    const fap::Frame& raw = faps[size_t(i)];
    if (raw.mask.none()) continue;  // face lost
    fap::Frame g = fap::expand_high_level(resolver.resolve(raw));
    if (track) {
      const TrackedFrame& tf = track->frames[size_t(i)];
      if (!tf.found) continue;
      if (o.train.render_mesh) {
        // The render of this frame's FAPs, and the frame aligned to it as `feri eval` aligns
        // a real frame to its render (the rigid landmarks' similarity).
        const fap::Frame shown = o.pose ? g : pose_free(g);
        deformer.deform(shown, mesh);
        comp.render(mesh, shown, render);
        const cv::Matx23d to_render =
            align_to_render(detector, img, render, tf.landmarks, landmarks_of(face.mesh, mesh)).similarity.matrix();
        const cv::Matx23d back = invert(to_render);
        for (cv::Point2f& p : mesh) p = apply(back, p);
        trainer.add(img, to_render, tf.curves, mesh, g);
        if (o.progress) o.progress("extract", i + 1 - o.first, end - o.first);
        continue;
      }
      const cv::Matx23d to_ref =
          fit_similarity(tf.landmarks, track->frames[size_t(neutral)].landmarks, rigid_landmarks()).matrix();
      // The mesh for the rigid ERI: deformed in the reference pose, mapped back into the frame.
      deformer.deform(pose_free(g), mesh);
      const cv::Matx23d back = invert(to_ref);
      for (cv::Point2f& p : mesh) p = apply(back, p);
      trainer.add(img, to_ref, tf.curves, mesh, g);
    } else {
      deformer.deform(g, mesh);
      const cv::Matx23d to_ref = fit_similarity(mesh, rest).matrix();
      trainer.add(img, to_ref, mesh_curves(face.mesh, mesh), mesh, g);
    }
    if (o.progress) o.progress("extract", i + 1 - o.first, end - o.first);
  }
  res.model = trainer.finish([&](int d, int t) {
    if (o.progress) o.progress("svr", d, t);
  });
  res.train_seconds = std::chrono::duration<double>(clock::now() - t1).count();
  WrinkleModelInfo& info = res.model.info;
  info.source = o.source.empty() ? std::filesystem::path(video).filename().string() : o.source;
  info.first_frame = o.first;
  info.end_frame = end;
  info.reference_frame = neutral;
  info.seconds = res.train_seconds;
  return res;
}

namespace {
std::string default_alignment() {
  const TrainOptions t = VideoTrainOptions{}.train;
  return t.render_mesh ? "render" : t.ratio.align ? "curves" : "none";
}
}  // namespace

std::filesystem::path default_wrinkle_model_path() {
  return data::cache_dir() / ("default-franck-0-950-" + default_alignment() + "-e" + std::to_string(kFeriExtraction) + "-t" +
                               std::to_string(kTrackerRevision) + ".feri");
}

std::shared_ptr<const WrinkleModel> default_wrinkle_model(const render::LandmarkDetector& detector,
                                                          const std::function<void(const std::string&)>& note) {
  const std::filesystem::path p = default_wrinkle_model_path();
  auto say = [&](const std::string& s) {
    if (note)
      note(s);
    else
      std::fprintf(stderr, "feri: %s\n", s.c_str());
  };
  if (std::filesystem::exists(p)) {
    try {
      auto m = std::make_shared<const WrinkleModel>(load_model(p));
      if (m->info.alignment == default_alignment() && m->info.extraction == kFeriExtraction) return m;
      say("the cached default wrinkle model was extracted otherwise than today's training; training it again");
    } catch (const ModelError& e) {
      say(std::string("the cached default wrinkle model is unusable (") + e.what() + "); training it again");
    }
  }
  const std::filesystem::path video = data::require(data::Item::FranckVideo);
  say("training the default wrinkle model on " + video.filename().string() + " frames 0-949 (once; cached in " +
      p.parent_path().string() + ") ...");
  VideoTrainOptions o;
  VideoTrainResult r = train_from_video(video.string(), detector, o);
  const std::string bytes = serialise_model(r.model);
  std::filesystem::create_directories(p.parent_path());
  const std::filesystem::path tmp = p.string() + ".part." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    if (!f) throw ModelError(tmp.string() + ": cannot write the default wrinkle model");
  }
  std::filesystem::rename(tmp, p);
  return std::make_shared<const WrinkleModel>(std::move(r.model));
}

}  // namespace feri
