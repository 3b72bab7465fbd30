// The FERI masks from the seven edge curves: F inside the face outline, S the union of the
// six feature regions (brows, eyes, nose, mouth), W = F - S the wrinkle region. Each curve
// is first represented by its polar spline (feri/wrinkle/polar_spline.h), then filled.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "feri/wrinkle/polar_spline.h"
#include "render/curves.h"
#include "render/face_model.h"

namespace feri {

using render::CurvePoints;  // the seven curves' points in render::kCurves' order

// The mesh's seven curves at the given vertex positions (deformed or rest).
CurvePoints mesh_curves(const render::Mesh& mesh, std::span<const cv::Point2f> vertices);
// The same curves mapped by an affine transform (2x3, double).
CurvePoints transform_curves(const CurvePoints& c, const cv::Matx23d& m);

struct MaskOptions {
  int samples = 128;       // points of each spline polygon
  int feature_margin = 0;  // grow S by this many pixels (before W = F - S)
  int outline_margin = 0;  // shrink F by this many pixels (keeps W off the silhouette edge)
};

struct Masks {
  cv::Mat F, S, W;  // CV_8U, 255 inside, 0 outside, all of the requested size
};

// Masks of the curves in an image of `size`. S is the union of the six feature regions
// (clipped to nothing: a region may reach outside F); W = F and not S, so W and S are
// disjoint, W lies inside F and W together with (S within F) is exactly F.
Masks make_masks(const CurvePoints& curves, cv::Size size, const MaskOptions& options = {});
// Only the wrinkle region, inside `roi` of an image of `size` (the rest of the result is 0).
void wrinkle_mask(const CurvePoints& curves, cv::Size size, cv::Rect roi, cv::Mat& w, const MaskOptions& options = {});

}  // namespace feri
