// Head pose: absolute (camera frame), for the choice of the neutral frame, and relative to
// the neutral frame in the renderer's own model (NeutralPose), for FAPs 48-50 and the
// stabilisation every other FAP is measured after.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "feri/track/landmark_geometry.h"
#include "render/similarity.h"

namespace feri {

// The least-squares similarity (render/similarity.h): the stabilisation fits it on the
// rigid landmarks.
using render::Similarity;
using render::fit_similarity;
// Head pose in radians, each positive in its FAP's direction: pitch down (48), yaw to the
// face's left (49), roll to the face's right (50). Absolute (camera frame): the choice of
// the neutral frame uses it; FAPs 48-50 come from NeutralPose.
struct HeadPose {
  double pitch = 0, yaw = 0, roll = 0;
};
// Roll from the eye line; yaw and pitch from cv::solvePnP of the rigid landmarks against a
// generic 3D face (a pinhole camera with focal length = the image width).
HeadPose estimate_pose(std::span<const cv::Point2f> landmarks, cv::Size image);

// The stabilised landmarks of frame f: its landmarks mapped into the neutral frame's pose by
// the similarity of the rigid landmarks (image-plane motion only; encode_track undoes the
// head turn as well, through NeutralPose).
std::vector<cv::Point2f> stabilise(std::span<const cv::Point2f> frame, std::span<const cv::Point2f> neutral);

// Head pose of a frame relative to the neutral frame, in the renderer's own model
// (render::Deformer): every landmark has the mesh template's depth (template units towards
// the viewer, times the scale of the similarity from the template's landmark vertices to
// the neutral landmarks, as render/fit.cpp scales them), and a frame is the neutral landmarks
// turned by yaw and pitch through those depths (weak perspective: x cos yaw + depth sin yaw,
// y cos pitch + depth sin pitch), rolled in the image plane, scaled and moved:
//   p = scale R(roll) (x cos(yaw) + d sin(yaw), y cos(pitch) + d sin(pitch)) + t
// with x, y relative to the neutral rigid landmarks' centroid, R(roll) counter-clockwise on
// screen for positive roll. Fitted on the rigid landmarks (eye corners and nose bridge; the
// outer corners' height, which the lids and brows pull, counts for less) by Gauss-Newton
// with Huber weights (a stray landmark does not tilt the pose). Angles are positive in
// their FAPs' directions, so FAPs 48-50 are the angles themselves.
struct RelativePose {
  double pitch = 0, yaw = 0, roll = 0, scale = 1;
  cv::Point2d t;  // image position of the neutral centroid
};
class NeutralPose {
 public:
  // windows: per landmark, the side in pixels of the image window its flow follows
  // (Track::windows); the rigid landmarks the pose rests on then move by the mean template
  // depth under their windows, as the windows' picture does. Empty or 0: each point's own
  // depth (a mesh's own vertices). Throws std::runtime_error when the mesh template (the
  // depths) cannot be loaded.
  explicit NeutralPose(std::span<const cv::Point2f> neutral, std::span<const int> windows = {});
  RelativePose fit(std::span<const cv::Point2f> frame) const;
  // Landmark i of the neutral frame moved by the pose (the model above).
  cv::Point2f apply(const RelativePose& pose, size_t i, cv::Point2f neutral_point) const;
  // The frame's landmarks with the pose undone (each by its own depth): the neutral frame's
  // pose, so that the remaining displacements are the expression's.
  std::vector<cv::Point2f> stabilise(std::span<const cv::Point2f> frame, const RelativePose& pose) const;
  float depth(size_t landmark) const { return depth_[landmark]; }  // pixels

 private:
  std::vector<cv::Point2f> neutral_;
  std::vector<float> depth_;
  cv::Point2d centre_;
};

}  // namespace feri
