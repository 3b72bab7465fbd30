// The shape-varying mechanism: FAPs to deformed mesh vertices.
//
// Feature vertices move by value x FAPU along each FAP's direction (fap::fap_influences:
// a FAP's own point, plus the points it carries, e.g. the jaw the lower lip); FAPs acting on
// one point add. Border vertices never move, nor, for expressions, the template's two
// rings outside the face outline. Passive vertices follow by a thin-plate spline through
// those vertices' displacements, precomputed per face, so a frame costs one matrix-vector
// product; the brows' share of it fades out towards the eye corners' level (the canthal
// tendons hold the skin there). Head rotation (the head group, FAPs 48-50) turns every vertex about the
// head pivot, roll in the image plane and yaw/pitch through the vertex depths (weak
// perspective), faded to zero towards the fixed border by the same spline.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "fap/fap.h"
#include "render/face_model.h"

namespace feri::render {

class Deformer {
 public:
  explicit Deformer(const FaceModel& face);
  Deformer(Deformer&&) noexcept;
  Deformer& operator=(Deformer&&) noexcept;
  ~Deformer();

  // Deformed positions of every mesh vertex for a resolved frame (every FAP has a value;
  // FAP 1/2 already expanded by fap::expand_high_level when wanted).
  void deform(const fap::Frame& resolved, std::vector<cv::Point2f>& out) const;
  std::vector<cv::Point2f> deform(const fap::Frame& resolved) const;

  const std::vector<cv::Point2f>& rest() const { return rest_; }
  cv::Point2f pivot() const { return pivot_; }
  // FAPs the mesh cannot show (tongue 43-47, ears 65-68, thrusts and pupils): the renderer
  // warns once when a file moves them.
  static bool ignored(int fap);

 private:
  std::vector<cv::Point2f> rest_;
  std::vector<float> depth_;
  // Per FAP 3..68: (vertex, weight) pairs it moves and its image-frame unit direction x unit.
  struct Move {
    int vertex;
    float dx, dy;  // image pixels per FAP value unit
  };
  std::vector<Move> moves_[fap::kNumFaps + 1];
  std::vector<int> control_, passive_;  // vertex indices
  std::vector<float> head_weight_;      // per vertex: 1 on the face, fading to 0 at the border
  std::vector<float> spline_;           // passive x control, row-major
  cv::Point2f pivot_;

  void hold_canthal_skin(const FaceModel& face);  // after the spline and the head weights
};

}  // namespace feri::render
