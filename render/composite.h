// The compositor: one output frame from the photo and the deformed mesh.
//
//  1. The piecewise-affine warp of the whole photo (render/warp.h).
//  2. Eyes: inside each deformed eye opening, the photo's own eye (sclera and iris) moved
//     rigidly with the eye corners, never stretched, so lids close over it; the iris turns
//     with FAPs 23-26 and the place it leaves shows sclera.
//  3. Mouth: where the lips part, column by column, the mouth's inside (render/composite.cpp:
//     MouthInterior), so an open mouth never shows stretched lip skin: upper teeth fixed to
//     the head and lower teeth moving with the jaw, each tooth shaded, in front of the
//     tongue and the dark cavity.
//  4. Layers multiply in last, through the hook.
// Source layers (the wrinkle model in `feri render`) instead change the photo before the
// warp: what they write is carried with the skin like the photo's own texture, and costs
// only their own pixels (the warp visits every moving pixel anyway).
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "fap/fap.h"
#include "render/face_model.h"
#include "render/warp.h"

namespace feri::render {

// A layer applied to the finished frame: (frame, deformed vertices, resolved FAP frame).
using Layer = std::function<void(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, const fap::Frame& f)>;
// A source layer for frame f: writes its pixels of `source` (a copy of the photo the
// compositor keeps between frames) from `photo`, every frame, so nothing accumulates.
using SourceLayer = std::function<void(const cv::Mat& photo, cv::Mat& source, const fap::Frame& f)>;

class Compositor {
 public:
  // photo: the face's 8-bit BGR photo (kept by reference: it must outlive the compositor).
  Compositor(const FaceModel& face, const cv::Mat& photo, int threads = 0);

  void render(const std::vector<cv::Point2f>& deformed, const fap::Frame& resolved, cv::Mat& out);
  void add_layer(Layer layer) { layers_.push_back(std::move(layer)); }
  void add_source_layer(SourceLayer layer);

 private:
  struct Eye {
    std::vector<int> triangles;  // Region::EyeLeft/EyeRight
    int corner_a = -1, corner_b = -1;
    cv::Point2f pupil;          // in the photo
    float iris_radius = 0;
    float eyeball_radius = 0;   // for FAP 23-26 angle to shift
    cv::Vec3b sclera;           // typical sclera colour of the photo
    int yaw_fap, pitch_fap;
  };
  void composite_eye(const Eye& e, const std::vector<cv::Point2f>& deformed, const fap::Frame& f, cv::Mat& out) const;
  void composite_mouth(const std::vector<cv::Point2f>& deformed, cv::Mat& out) const;
  // The height of the mouth's opening (its interior triangles) in each pixel column from
  // the mouth's left end to its right end.
  struct MouthColumns {
    std::vector<int> top;  // first row of each column, relative to the mask's box (-1: empty)
    std::vector<float> height;
    float at(float u) const;  // at u in [0, 1] from the left end to the right, interpolated
  };
  static MouthColumns columns_of(const cv::Mat& mask);
  // The mouth's inside in the rest (photo) frame: the line where the lips meet at rest,
  // which the teeth are placed by, and what moves them.
  struct MouthInterior {
    std::vector<cv::Point2f> line;  // the inner lips' midpoints at rest, left to right
    std::vector<int> head;          // vertices moved by the head only (the eye corners)
    int chin = -1;                  // 2.1: the jaw's motion
    cv::Point2f centre;             // the mouth corners' midpoint at rest
    cv::Vec3f enamel;               // the lit teeth's colour, from the photo's sclera
    float line_y(float x) const;    // the line's height at x (held beyond its ends)
  };

  const cv::Mat& photo_;
  const Mesh& mesh_;
  Warper warper_;
  std::vector<Tri> tris_;
  std::vector<cv::Point2f> rest_;
  std::vector<int> mouth_tris_;
  Eye eyes_[2];
  float mouth_width_ = 1;
  MouthColumns rest_mouth_;  // the photo's own mouth opening
  MouthInterior interior_;
  float light_ = 1;  // the photo's light on the face (1: well lit)
  std::vector<Layer> layers_;
  std::vector<SourceLayer> source_layers_;
  cv::Mat source_;  // the photo as the source layers leave it (empty without them)
};

}  // namespace feri::render
