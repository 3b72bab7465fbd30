#include "feri/track/edge_curves.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "feri/track/landmark_geometry.h"

namespace feri {
namespace {

using namespace landmark_geometry;
using render::kCurves;

// Closed uniform Catmull-Rom spline through `ctrl`, resampled to n points evenly spaced by
// arc length, the first at ctrl[0].
std::vector<cv::Point2f> resample_closed(const std::vector<cv::Point2f>& ctrl, int n) {
  const int m = int(ctrl.size());
  constexpr int kSub = 8;
  std::vector<cv::Point2f> poly;
  poly.reserve(size_t(m * kSub + 1));
  for (int i = 0; i < m; ++i) {
    const cv::Point2f p0 = ctrl[(i + m - 1) % m], p1 = ctrl[i], p2 = ctrl[(i + 1) % m], p3 = ctrl[(i + 2) % m];
    for (int k = 0; k < kSub; ++k) {
      const float t = float(k) / kSub, t2 = t * t, t3 = t2 * t;
      poly.push_back(0.5f * ((2 * p1) + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (3 * p1 - p0 - 3 * p2 + p3) * t3));
    }
  }
  poly.push_back(ctrl[0]);
  std::vector<double> cum(poly.size(), 0.0);
  for (size_t i = 1; i < poly.size(); ++i) cum[i] = cum[i - 1] + norm(poly[i] - poly[i - 1]);
  const double total = cum.back();
  std::vector<cv::Point2f> out;
  out.reserve(size_t(n));
  size_t j = 0;
  for (int k = 0; k < n; ++k) {
    const double s = total * k / n;
    while (j + 2 < poly.size() && cum[j + 1] < s) ++j;
    const double seg = cum[j + 1] - cum[j];
    const float t = seg > 0 ? float((s - cum[j]) / seg) : 0.f;
    out.push_back(poly[j] + (poly[j + 1] - poly[j]) * t);
  }
  return out;
}

}  // namespace

render::CurvePoints edge_curves(std::span<const cv::Point2f> lm) {
  const cv::Point2f er = eye_right(lm), el = eye_left(lm);
  const float iod = float(std::max(1e-3, norm(el - er)));
  const cv::Point2f e = (el - er) * (1.0f / iod);  // along the eye line, towards the image's right
  const cv::Point2f u(e.y, -e.x);                  // up the face (image y decreases)
  render::CurvePoints out;
  std::vector<cv::Point2f> c;

  // outline: jaw 0..16, then an elliptic arc over the forehead back to 0.
  for (int i = 0; i <= 16; ++i) c.push_back(lm[i]);
  {
    const cv::Point2f centre = (lm[0] + lm[16]) * 0.5f;
    const float a = float(norm(lm[16] - lm[0])) * 0.5f;
    float brow = 0;
    for (int i = 17; i <= 26; ++i) brow = std::max(brow, (lm[i] - centre).dot(u));
    const float h = brow + 0.7f * iod;
    const cv::Point2f ax = (lm[16] - lm[0]) * (0.5f / std::max(a, 1e-3f));
    for (int k = 1; k <= 7; ++k) {
      const float th = float(std::numbers::pi) * float(k) / 8.f;
      c.push_back(centre + ax * (a * std::cos(th)) + u * (h * std::sin(th)));
    }
  }
  out[0] = resample_closed(c, kCurves[0].samples);

  // brows: the landmark line offset up, then back offset down (a closed band).
  const float t = 0.06f * iod;
  auto brow = [&](int first) {
    std::vector<cv::Point2f> b;
    for (int i = first; i < first + 5; ++i) b.push_back(lm[i] + u * t);
    for (int i = first + 4; i >= first; --i) b.push_back(lm[i] - u * t);
    return b;
  };
  out[1] = resample_closed(brow(22), kCurves[1].samples);  // face's left brow: landmarks 22..26
  out[2] = resample_closed(brow(17), kCurves[2].samples);

  auto range = [&](int first, int last) {
    std::vector<cv::Point2f> r;
    for (int i = first; i <= last; ++i) r.push_back(lm[i]);
    return r;
  };
  out[3] = resample_closed(range(42, 47), kCurves[3].samples);
  out[4] = resample_closed(range(36, 41), kCurves[4].samples);

  // nose: bridge top, down the image-right side round the nostrils, up the other side.
  {
    const cv::Point2f sl = lm[35] - lm[33], sr = lm[31] - lm[33];
    std::vector<cv::Point2f> n = {lm[27], lm[29] + sl * 0.6f, lm[35] + sl * 0.3f, lm[35], lm[34],
                                  lm[33], lm[32],              lm[31], lm[31] + sr * 0.3f, lm[29] + sr * 0.6f};
    out[5] = resample_closed(n, kCurves[5].samples);
  }
  out[6] = resample_closed(range(48, 59), kCurves[6].samples);
  return out;
}

}  // namespace feri
