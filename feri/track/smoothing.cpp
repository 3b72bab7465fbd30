#include "feri/track/smoothing.h"

#include <algorithm>

#include "feri/track/head_pose.h"
#include "render/face_model.h"

namespace feri {

void smooth_without_lag(Track& track, const OneEuroParams& params) {
  const double dt = track.rate.num > 0 ? double(track.rate.den) / double(track.rate.num) : 1.0 / 25;
  std::vector<OneEuroFilter> filters(2 * render::kNumLandmarks, OneEuroFilter(params));
  // Near a run's ends one of the two filters has only just started and passes its raw
  // input, while the other is still settling from the far side: the one that just started
  // takes over there (over kEdge frames). Plain halves would put half the backward filter's
  // lag on a first frame chosen as the neutral, an offset on every FAP.
  constexpr double kEdge = 5;
  const size_t n = track.frames.size();
  for (size_t first = 0; first < n;) {
    const auto usable = [&](size_t i) {
      return track.frames[i].found && track.frames[i].unsmoothed.size() == track.frames[i].landmarks.size();
    };
    if (!usable(first)) {
      ++first;
      continue;
    }
    size_t end = first + 1;  // a run: until a lost frame or a detection (the tracker restarts its filters)
    while (end < n && usable(end) && !track.frames[end].detected) ++end;
    for (auto& flt : filters) flt.reset();
    const double iod = std::max(1e-3, inter_ocular(track.frames[end - 1].unsmoothed));
    for (size_t i = end; i-- > first;) {
      TrackedFrame& f = track.frames[i];
      const double wf = std::min(1.0, double(end - 1 - i) / kEdge), wb = std::min(1.0, double(i - first) / kEdge);
      const double b = wf + wb > 0 ? wb / (wf + wb) : 0.5;
      for (size_t k = 0; k < f.landmarks.size(); ++k) {
        const double bx = filters[2 * k](f.unsmoothed[k].x / iod, dt) * iod;
        const double by = filters[2 * k + 1](f.unsmoothed[k].y / iod, dt) * iod;
        f.landmarks[k] = cv::Point2f(float((1 - b) * f.landmarks[k].x + b * bx), float((1 - b) * f.landmarks[k].y + b * by));
      }
      f.pose = estimate_pose(f.landmarks, track.size);
    }
    first = end;
  }
}

}  // namespace feri
