// Measures on 68 iBUG landmarks (image pixels) that every stage of the tracker shares.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <span>

namespace feri {

// The distance between the eye centres (the means of the eye contours).
double inter_ocular(std::span<const cv::Point2f> landmarks);

// The rigid landmarks: eye corners and the nose, which no expression moves much. The
// similarity stabilisation and the tracker's box and loss checks rest on them.
std::span<const int> rigid_landmarks();

namespace landmark_geometry {

// 27, the top of the nose bridge, moves a little with the brows, as the skin there does, so
// the stabilisation takes part of a brow raise away; it stays because without it other
// motion leaks into the eyelid points.
constexpr int kRigid[] = {36, 39, 42, 45, 27, 28, 29, 30, 31, 32, 33, 34, 35};

// The landmarks the head pose relative to the neutral frame rests on (NeutralPose, whose
// stabilisation every FAP is measured after): the points no FAP moves, the eye corners, the
// nose bridge and the columella base. Not the nose tip and nostrils (FAPs 61-64 move them,
// so a flared nostril or a bent tip would turn the head), nor the nostrils' inner points
// 32/34 (they move with the flare), nor 29, low on the bridge, which the renderer moves with
// the tip's raise or bend (FAPs 63/64).
constexpr int kPose[] = {36, 39, 42, 45, 27, 28, 33};

inline double norm(cv::Point2f p) { return std::hypot(double(p.x), double(p.y)); }

inline cv::Point2f mean_of(std::span<const cv::Point2f> lm, int first, int last) {
  cv::Point2f s(0, 0);
  for (int i = first; i <= last; ++i) s += lm[i];
  return s * (1.0f / float(last - first + 1));
}

inline cv::Point2f eye_right(std::span<const cv::Point2f> lm) { return mean_of(lm, 36, 41); }  // image left
inline cv::Point2f eye_left(std::span<const cv::Point2f> lm) { return mean_of(lm, 42, 47); }   // image right

inline bool is_in(std::span<const int> landmarks, size_t i) {
  for (int r : landmarks)
    if (size_t(r) == i) return true;
  return false;
}
inline bool is_rigid(size_t i) { return is_in(kRigid, i); }
inline bool is_pose_point(size_t i) { return is_in(kPose, i); }

}  // namespace landmark_geometry
}  // namespace feri
