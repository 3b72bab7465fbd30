#include "feri/track/smoothing.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "feri/track/head_pose.h"

namespace feri {

namespace {

// One landmark's run of positions, smoothed in place by a second-order Butterworth low-pass
// run forwards and then backwards. Each pass starts settled on its first value, so a run's
// first frame (a neutral frame, often) keeps its place.
void butterworth_zero_phase(std::vector<cv::Point2d>& x, double cutoff_hz, double dt) {
  if (x.size() < 3) return;
  const double k = std::tan(std::numbers::pi * std::min(cutoff_hz * dt, 0.49));
  const double norm = 1 / (1 + std::numbers::sqrt2 * k + k * k);
  const double b0 = k * k * norm, b1 = 2 * b0, a1 = 2 * (k * k - 1) * norm, a2 = (1 - std::numbers::sqrt2 * k + k * k) * norm;
  auto pass = [&](auto first, auto last) {
    cv::Point2d x1 = *first, x2 = *first, y1 = *first, y2 = *first;
    for (auto it = first; it != last; ++it) {
      const cv::Point2d in = *it, y = b0 * in + b1 * x1 + b0 * x2 - a1 * y1 - a2 * y2;
      x2 = x1, x1 = in, y2 = y1, y1 = y;
      *it = y;
    }
  };
  pass(x.begin(), x.end());
  pass(x.rbegin(), x.rend());
}

}  // namespace

void smooth_without_lag(Track& track, double cutoff_hz) {
  const double dt = track.rate.num > 0 ? double(track.rate.den) / double(track.rate.num) : 1.0 / 25;
  const size_t n = track.frames.size();
  const auto usable = [&](size_t i) {
    return track.frames[i].found && track.frames[i].unsmoothed.size() == track.frames[i].landmarks.size();
  };
  for (size_t first = 0; first < n;) {
    if (!usable(first)) {
      ++first;
      continue;
    }
    size_t end = first + 1;  // a run: until a lost frame or a detection (the tracker restarts there)
    while (end < n && usable(end) && !track.frames[end].detected) ++end;
    std::vector<cv::Point2d> p(end - first);
    for (size_t k = 0; k < track.frames[first].landmarks.size(); ++k) {
      for (size_t i = first; i < end; ++i) p[i - first] = cv::Point2d(track.frames[i].unsmoothed[k]);
      butterworth_zero_phase(p, cutoff_hz, dt);
      for (size_t i = first; i < end; ++i) track.frames[i].landmarks[k] = cv::Point2f(p[i - first]);
    }
    for (size_t i = first; i < end; ++i) track.frames[i].pose = estimate_pose(track.frames[i].landmarks, track.size);
    first = end;
  }
}

}  // namespace feri
