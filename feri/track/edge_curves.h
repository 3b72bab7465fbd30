// The seven edge curves of the FERI method (render/curves.h) from 68 landmarks, densely and
// evenly sampled.
#pragma once

#include <opencv2/core.hpp>
#include <span>

#include "render/curves.h"

namespace feri {

// Closed Catmull-Rom splines through control points derived from the landmarks, resampled
// by arc length to render::kCurves' sample counts, starting at a fixed landmark so that
// sample i corresponds frame to frame.
render::CurvePoints edge_curves(std::span<const cv::Point2f> landmarks);

}  // namespace feri
