// A closed curve as a periodic cubic spline in polar coordinates about its centroid:
// r(theta) = sum_k c_k B((theta / 2pi) K - k), a uniform periodic cubic B-spline with K
// coefficients, fitted by least squares (with a small second-difference penalty so that a
// knot interval without data stays smooth) to the curve's points. This is the FERI method's
// representation of the seven edge curves; a star-shaped curve (every ray from the centroid
// crosses it once) is represented exactly up to the spline's smoothness.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <vector>

namespace feri {

class PolarSpline {
 public:
  PolarSpline() = default;
  // Fits the closed curve through `points` (in order; the first point is not repeated).
  // knots <= 0: automatic (half the number of points, between 6 and 32). Needs >= 3 points;
  // throws std::invalid_argument otherwise.
  static PolarSpline fit(std::span<const cv::Point2f> points, int knots = 0);

  cv::Point2d centroid() const { return c_; }
  int knots() const { return int(coef_.size()); }
  double radius(double theta) const;  // theta in radians, image orientation (atan2(dy, dx))
  cv::Point2f at(double theta) const;
  // n points at equal angles starting at theta = 0 (a closed polygon, not repeated).
  std::vector<cv::Point2f> sample(int n) const;

 private:
  cv::Point2d c_;
  std::vector<double> coef_;
};

}  // namespace feri
