// The piecewise-affine map between two placements of one triangle mesh, pixel by pixel: the
// ratio images (frame onto the reference mesh) and the wrinkle layer (canonical R onto the
// target face) walk it span by span or pixel by pixel.
#pragma once

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <span>

#include "render/warp.h"

namespace feri {

// Calls span(y, x0, x1, u, v, du, dv) for every row span of triangle t inside `clip` at the
// positions `dst`: pixel centres x0..x1-1 of row y, the first mapped by the triangle's
// affine map onto the positions `src` to (u, v) and each next one (du, dv) further. Spans
// are half-open on both axes (top-left rule), so pixels on an edge shared by two triangles
// are visited once.
template <class Fn>
void for_each_mapped_span(std::span<const cv::Point2f> dst, std::span<const cv::Point2f> src, const render::Tri& t,
                          cv::Rect clip, Fn&& span) {
  const cv::Point2f p[3] = {dst[size_t(t[0])], dst[size_t(t[1])], dst[size_t(t[2])]};
  const float ymin = std::min({p[0].y, p[1].y, p[2].y}), ymax = std::max({p[0].y, p[1].y, p[2].y});
  const int y0 = std::max(clip.y, int(std::ceil(ymin))), y1 = std::min(clip.y + clip.height, int(std::ceil(ymax)));
  if (y0 >= y1) return;
  const cv::Point2f s[3] = {src[size_t(t[0])], src[size_t(t[1])], src[size_t(t[2])]};
  const double d00 = p[1].x - p[0].x, d01 = p[2].x - p[0].x, d10 = p[1].y - p[0].y, d11 = p[2].y - p[0].y;
  const double det = d00 * d11 - d01 * d10;
  if (std::abs(det) < 1e-9) return;
  const double i00 = d11 / det, i01 = -d01 / det, i10 = -d10 / det, i11 = d00 / det;
  const double s00 = s[1].x - s[0].x, s01 = s[2].x - s[0].x, s10 = s[1].y - s[0].y, s11 = s[2].y - s[0].y;
  // src = A (dst - p0) + s0
  const double a00 = s00 * i00 + s01 * i10, a01 = s00 * i01 + s01 * i11;
  const double a10 = s10 * i00 + s11 * i10, a11 = s10 * i01 + s11 * i11;
  // The two edges crossing a row: with the corners sorted by y (q0 <= q1 <= q2), q0-q2 and
  // q0-q1 above q1, q0-q2 and q1-q2 from q1 on; each crossing from the edge's upper end.
  cv::Point2f q[3] = {p[0], p[1], p[2]};
  if (q[1].y < q[0].y) std::swap(q[0], q[1]);
  if (q[2].y < q[1].y) std::swap(q[1], q[2]);
  if (q[1].y < q[0].y) std::swap(q[0], q[1]);
  auto cross = [](const cv::Point2f& a, const cv::Point2f& b, float fy) {
    return a.x + (fy - a.y) * (b.x - a.x) / (b.y - a.y);
  };
  for (int y = y0; y < y1; ++y) {
    const float fy = float(y);
    float xs[2] = {cross(q[0], q[2], fy), fy < q[1].y ? cross(q[0], q[1], fy) : cross(q[1], q[2], fy)};
    if (xs[0] > xs[1]) std::swap(xs[0], xs[1]);
    const int x0 = std::max(clip.x, int(std::ceil(xs[0]))), x1 = std::min(clip.x + clip.width, int(std::ceil(xs[1])));
    if (x0 >= x1) continue;
    const double dx0 = x0 - p[0].x, dy = y - p[0].y;
    span(y, x0, x1, float(a00 * dx0 + a01 * dy + s[0].x), float(a10 * dx0 + a11 * dy + s[0].y), float(a00),
         float(a10));
  }
}

// Calls fn(x, y, u, v) for every pixel centre (x, y) inside `clip` covered by a triangle of
// the mesh at positions `dst`, with (u, v) the same point mapped onto the positions `src`
// (for_each_mapped_span's spans, pixel by pixel).
template <class Fn>
void for_each_mapped_pixel(std::span<const cv::Point2f> dst, std::span<const cv::Point2f> src,
                           std::span<const render::Tri> tris, cv::Rect clip, Fn&& fn) {
  for (const render::Tri& t : tris)
    for_each_mapped_span(dst, src, t, clip, [&](int y, int x0, int x1, float u, float v, float du, float dv) {
      for (int x = x0; x < x1; ++x) fn(x, y, u + float(x - x0) * du, v + float(x - x0) * dv);
    });
}

}  // namespace feri
