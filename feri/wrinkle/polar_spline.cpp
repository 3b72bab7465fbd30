#include "feri/wrinkle/polar_spline.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace feri {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

// Uniform cubic B-spline basis at t in [0, 1): weights of coefficients i-1, i, i+1, i+2.
inline void basis(double t, double w[4]) {
  const double t2 = t * t, t3 = t2 * t, s = 1 - t;
  w[0] = s * s * s / 6;
  w[1] = (3 * t3 - 6 * t2 + 4) / 6;
  w[2] = (-3 * t3 + 3 * t2 + 3 * t + 1) / 6;
  w[3] = t3 / 6;
}

// Knot interval and local parameter of an angle, for K coefficients.
inline int locate(double theta, int k, double& t) {
  double u = theta / kTwoPi;
  u -= std::floor(u);
  u *= k;
  int i = int(u);
  if (i >= k) i = k - 1;
  t = u - i;
  return i;
}

}  // namespace

PolarSpline PolarSpline::fit(std::span<const cv::Point2f> pts, int knots) {
  const int n = int(pts.size());
  if (n < 3) throw std::invalid_argument("polar spline: a closed curve needs at least 3 points");
  // Area centroid of the polygon (independent of how unevenly it is sampled); the mean of
  // the points when the polygon is degenerate.
  double a2 = 0, cx = 0, cy = 0, mx = 0, my = 0;
  for (int i = 0; i < n; ++i) {
    const cv::Point2d p = pts[size_t(i)], q = pts[size_t((i + 1) % n)];
    const double cr = p.x * q.y - q.x * p.y;
    a2 += cr;
    cx += (p.x + q.x) * cr;
    cy += (p.y + q.y) * cr;
    mx += p.x;
    my += p.y;
  }
  PolarSpline s;
  if (std::abs(a2) > 1e-6)
    s.c_ = {cx / (3 * a2), cy / (3 * a2)};
  else
    s.c_ = {mx / n, my / n};
  const int k = knots > 0 ? std::max(knots, 4) : std::clamp(n / 2, 6, 32);

  Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(k, k);
  Eigen::VectorXd atb = Eigen::VectorXd::Zero(k);
  for (int i = 0; i < n; ++i) {
    const double dx = pts[size_t(i)].x - s.c_.x, dy = pts[size_t(i)].y - s.c_.y;
    const double r = std::hypot(dx, dy);
    double t, w[4];
    const int j = locate(std::atan2(dy, dx), k, t);
    basis(t, w);
    int idx[4];
    for (int a = 0; a < 4; ++a) idx[a] = ((j + a - 1) % k + k) % k;
    for (int a = 0; a < 4; ++a) {
      atb(idx[a]) += w[a] * r;
      for (int b = 0; b < 4; ++b) ata(idx[a], idx[b]) += w[a] * w[b];
    }
  }
  // Second-difference penalty, scaled to the data weight per coefficient.
  const double lambda = 1e-3 * double(n) / k;
  for (int i = 0; i < k; ++i) {
    const int idx[3] = {(i + k - 1) % k, i, (i + 1) % k};
    const double d[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) ata(idx[a], idx[b]) += lambda * d[a] * d[b];
  }
  const Eigen::VectorXd c = ata.ldlt().solve(atb);
  s.coef_.assign(c.data(), c.data() + k);
  return s;
}

double PolarSpline::radius(double theta) const {
  const int k = int(coef_.size());
  if (k == 0) return 0;
  double t, w[4];
  const int j = locate(theta, k, t);
  basis(t, w);
  // Coefficients j-1 .. j+2, wrapped (no integer division: the masks evaluate this for
  // every polygon vertex of every frame).
  const int i0 = j == 0 ? k - 1 : j - 1, i2 = j + 1 == k ? 0 : j + 1, i3 = i2 + 1 == k ? 0 : i2 + 1;
  double r = 0;
  r += w[0] * coef_[size_t(i0)];
  r += w[1] * coef_[size_t(j)];
  r += w[2] * coef_[size_t(i2)];
  r += w[3] * coef_[size_t(i3)];
  return std::max(0.0, r);
}

cv::Point2f PolarSpline::at(double theta) const {
  const double r = radius(theta);
  return {float(c_.x + r * std::cos(theta)), float(c_.y + r * std::sin(theta))};
}

std::vector<cv::Point2f> PolarSpline::sample(int n) const {
  std::vector<cv::Point2f> out;
  out.reserve(size_t(std::max(n, 0)));
  for (int i = 0; i < n; ++i) out.push_back(at(kTwoPi * i / n));
  return out;
}

}  // namespace feri
