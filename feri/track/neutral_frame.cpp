#include "feri/track/neutral_frame.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "feri/track/landmark_geometry.h"

namespace feri {
namespace {

using namespace landmark_geometry;

struct Shape {
  double mouth_open, mouth_width, brow, eye_open;
};
Shape shape_of(std::span<const cv::Point2f> lm) {
  const cv::Point2f er = eye_right(lm), el = eye_left(lm);
  const double iod = std::max(1e-6, norm(el - er));
  const cv::Point2f e = (el - er) * float(1 / iod), u(e.y, -e.x), mid = (er + el) * 0.5f;
  Shape s;
  s.mouth_open = norm(lm[66] - lm[62]) / iod;
  s.mouth_width = norm(lm[54] - lm[48]) / iod;
  double b = 0;
  for (int i = 17; i <= 26; ++i) b += (lm[i] - mid).dot(u);
  s.brow = b / 10 / iod;
  s.eye_open = (norm(lm[37] - lm[41]) + norm(lm[38] - lm[40]) + norm(lm[43] - lm[47]) + norm(lm[44] - lm[46])) / 4 / iod;
  return s;
}

double median(std::vector<double> v) {  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

int64_t choose_neutral_frame(const Track& track, double window_seconds) {
  const int64_t window = window_seconds > 0 ? std::max<int64_t>(1, int64_t(std::llround(window_seconds * track.rate.value())))
                                            : int64_t(track.frames.size());
  std::vector<int64_t> cand;
  for (int64_t i = 0; i < int64_t(track.frames.size()) && i < window; ++i)
    if (track.frames[size_t(i)].found) cand.push_back(i);
  if (cand.empty())
    for (int64_t i = 0; i < int64_t(track.frames.size()); ++i)
      if (track.frames[size_t(i)].found) cand.push_back(i);
  if (cand.empty()) throw TrackError(track.source + ": no frame has a face to serve as the neutral frame");
  std::vector<Shape> shapes;
  std::vector<double> mw, br, eo, yaw, pitch, roll;
  for (int64_t i : cand) {
    const TrackedFrame& f = track.frames[size_t(i)];
    shapes.push_back(shape_of(f.landmarks));
    mw.push_back(shapes.back().mouth_width), br.push_back(shapes.back().brow), eo.push_back(shapes.back().eye_open);
    yaw.push_back(f.pose.yaw), pitch.push_back(f.pose.pitch), roll.push_back(f.pose.roll);
  }
  const double m_mw = median(mw), m_br = median(br), m_eo = median(eo);
  const double m_yaw = median(yaw), m_pitch = median(pitch), m_roll = median(roll);
  // The MPEG-4 neutral face has its lips in contact: only the frames among the lowest
  // quarter of the mouth openings compete (with the sum alone, a wider mouth at the median
  // width outscored a closed one by a hair, and the choice moved with the smoothing).
  std::vector<double> open;
  for (const Shape& s : shapes) open.push_back(s.mouth_open);
  std::sort(open.begin(), open.end());
  const double closed = open[(open.size() - 1) / 4];
  int64_t best = cand[0];
  double best_score = 1e300;
  for (size_t k = 0; k < cand.size(); ++k) {
    const Shape& s = shapes[k];
    if (s.mouth_open > closed) continue;
    const HeadPose& p = track.frames[size_t(cand[k])].pose;
    const double score = s.mouth_open + std::abs(s.mouth_width - m_mw) + std::abs(s.brow - m_br) +
                         std::abs(s.eye_open - m_eo) + std::abs(p.yaw - m_yaw) + std::abs(p.pitch - m_pitch) +
                         std::abs(p.roll - m_roll);
    if (score < best_score) best_score = score, best = cand[k];
  }
  return best;
}

}  // namespace feri
