#include "feri/wrinkle/performer.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "feri/track/encode.h"
#include "render/fit.h"
#include "render/video.h"

namespace feri {
namespace {

// The frame of a FAP file nearest the neutral face: the least sum of |value| over its
// transmitted FAPs (the earliest on a tie). A tracked file's neutral frame is all zeros.
int64_t zero_frame(const std::vector<fap::Frame>& faps) {
  int64_t best = 0;
  double best_sum = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < faps.size(); ++i) {
    if (faps[i].mask.none()) continue;
    double sum = 0;
    for (int k = 1; k <= fap::kNumFaps; ++k)
      if (faps[i].has(k)) sum += std::abs(double(faps[i].value(k)));
    if (sum < best_sum) best_sum = sum, best = int64_t(i);
  }
  return best;
}

}  // namespace

Performer open_performer(const std::string& video, const render::LandmarkDetector& detector, const PerformerOptions& o) {
  Performer p;
  p.video = video;
  p.neutral = o.neutral;
  if (o.fap_file.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    TrackOptions to;
    to.max_frames = o.max_frames;
    to.progress = o.track_progress;
    to.pose_tolerance = o.pose_tolerance;
    p.track = track_video(video, detector, to);
    if (o.neutral_fallback && p.neutral >= int64_t(p.track->frames.size())) p.neutral = -1;
    Encoded enc = encode_track(*p.track, p.neutral);
    p.neutral = enc.neutral;
    p.fapu = enc.fapu;
    p.faps = std::move(enc.frames);
    p.track_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } else {
    fap::Reader r = fap::Reader::open(o.fap_file);
    fap::Frame f;
    while (r.next(f)) p.faps.push_back(f);
    if (p.neutral < 0) p.neutral = zero_frame(p.faps);
  }
  return p;
}

void fit_reference(Performer& p, const render::LandmarkDetector& detector) {
  {
    render::VideoReader vr(p.video);
    cv::Mat img;
    for (int64_t i = 0; i <= p.neutral && vr.read(img); ++i)
      if (i == p.neutral) p.reference = img.clone();
    if (p.reference.empty())
      throw std::runtime_error(p.video + ": cannot decode the neutral frame " + std::to_string(p.neutral));
  }
  render::Photo photo;
  photo.path = p.video;
  photo.width = p.reference.cols;
  photo.height = p.reference.rows;
  p.face = render::fit_face(p.reference, photo, detector);
  if (p.fapu) p.face.fapu = *p.fapu;
}

std::vector<cv::Point2f> landmarks_of(const render::Mesh& m, const std::vector<cv::Point2f>& v) {
  std::vector<cv::Point2f> lm(static_cast<size_t>(render::kNumLandmarks));
  int found = 0;
  for (size_t i = 0; i < m.vertices.size(); ++i)
    if (const int k = m.vertices[i].landmark; k >= 0 && k < render::kNumLandmarks) lm[size_t(k)] = v[i], ++found;
  if (found < render::kNumLandmarks) throw std::invalid_argument("wrinkle model: the face mesh lacks landmark vertices");
  return lm;
}

}  // namespace feri
