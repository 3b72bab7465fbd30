// The least-squares similarity (rotation, uniform scale, translation) between two point
// sets, in closed form: the fit places the template by it, the stable landmarks resample
// the face by it, the tracker stabilises frames by it.
#pragma once

#include <cmath>
#include <opencv2/core.hpp>
#include <span>

namespace feri::render {

// x' = a x - b y + tx, y' = b x + a y + ty.
struct Similarity {
  double a = 1, b = 0, tx = 0, ty = 0;
  cv::Point2d operator()(cv::Point2d p) const { return {a * p.x - b * p.y + tx, b * p.x + a * p.y + ty}; }
  cv::Point2f operator()(cv::Point2f p) const {
    return {float(a * p.x - b * p.y + tx), float(b * p.x + a * p.y + ty)};
  }
  double scale() const { return std::hypot(a, b); }
  double angle() const { return std::atan2(b, a); }  // radians, image orientation
  cv::Matx23d matrix() const { return {a, -b, tx, b, a, ty}; }
};

// The similarity taking src[i] closest to dst[i] (least squares) for i in `indices` (all
// when empty). Coincident source points give the translation of the centroids alone.
Similarity fit_similarity(std::span<const cv::Point2f> src, std::span<const cv::Point2f> dst,
                          std::span<const int> indices = {});
Similarity fit_similarity(std::span<const cv::Point2d> src, std::span<const cv::Point2d> dst,
                          std::span<const int> indices = {});

}  // namespace feri::render
