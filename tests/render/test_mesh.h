// A realistic stand-in mesh for tests and benchmarks before the face template exists: a
// Delaunay triangulation (cv::Subdiv2D) of points on the image border plus jittered
// interior grid points, covering the whole image.
#pragma once

#include "render/warp.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <map>
#include <random>
#include <utility>
#include <vector>

namespace feri::test {

struct Mesh {
  std::vector<cv::Point2f> pts;
  std::vector<render::Tri> tris;
};

// Border points every `border_step` pixels (corners at (0,0) and (w-1,h-1)), an nx x ny grid
// of interior points jittered by up to a third of the spacing. Vertices lie on a 1/16 pixel
// grid, so affine images of them with dyadic coefficients are exact in float.
inline Mesh delaunay_mesh(cv::Size size, int nx = 10, int ny = 12, int border_step = 64, unsigned seed = 1) {
  Mesh m;
  const float W = float(size.width - 1), H = float(size.height - 1);
  auto add_border = [&](float len, auto point) {
    int n = std::max(1, int(std::lround(len / float(border_step))));
    for (int i = 0; i < n; ++i) m.pts.push_back(point(std::round(len * float(i) / float(n) * 16) / 16));
  };
  add_border(W, [&](float t) { return cv::Point2f(t, 0); });
  add_border(H, [&](float t) { return cv::Point2f(W, t); });
  add_border(W, [&](float t) { return cv::Point2f(W - t, H); });
  add_border(H, [&](float t) { return cv::Point2f(0, H - t); });
  std::mt19937 rng(seed);
  const float sx = W / float(nx + 1), sy = H / float(ny + 1);
  std::uniform_real_distribution<float> jx(-sx / 3, sx / 3), jy(-sy / 3, sy / 3);
  for (int j = 1; j <= ny; ++j)
    for (int i = 1; i <= nx; ++i)
      m.pts.emplace_back(std::round((sx * float(i) + jx(rng)) * 16) / 16, std::round((sy * float(j) + jy(rng)) * 16) / 16);

  cv::Subdiv2D sub(cv::Rect(0, 0, size.width, size.height));
  std::map<std::pair<float, float>, int> index;
  for (int i = 0; i < int(m.pts.size()); ++i) {
    sub.insert(m.pts[i]);
    index[{m.pts[i].x, m.pts[i].y}] = i;
  }
  std::vector<cv::Vec6f> list;
  sub.getTriangleList(list);
  for (const auto& t : list) {
    render::Tri tri;
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      auto it = index.find({t[2 * k], t[2 * k + 1]});
      if (it == index.end()) ok = false;  // one of Subdiv2D's outer virtual vertices
      else tri[k] = it->second;
    }
    if (ok) m.tris.push_back(tri);
  }
  return m;
}

inline bool on_border(cv::Point2f p, cv::Size size) {
  return p.x == 0 || p.y == 0 || p.x == float(size.width - 1) || p.y == float(size.height - 1);
}

// Interior vertices moved by uniform random offsets of up to `amp` pixels; border fixed.
inline std::vector<cv::Point2f> jitter(const Mesh& m, cv::Size size, float amp, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(-amp, amp);
  std::vector<cv::Point2f> out = m.pts;
  for (auto& p : out)
    if (!on_border(p, size)) p += cv::Point2f(d(rng), d(rng));
  return out;
}

// A face-like animation frame: vertices inside the central ellipse (where a face sits in a
// portrait) move by a smooth field of up to `amp` pixels that changes with `phase`.
inline std::vector<cv::Point2f> face_motion(const Mesh& m, cv::Size size, float amp, float phase) {
  std::vector<cv::Point2f> out = m.pts;
  const float cx = float(size.width) / 2, cy = float(size.height) * 0.45f;
  const float rx = float(size.width) * 0.28f, ry = float(size.height) * 0.30f;
  for (auto& p : out) {
    float u = (p.x - cx) / rx, v = (p.y - cy) / ry;
    float r2 = u * u + v * v;
    if (r2 >= 1) continue;
    float fall = (1 - r2);
    p.x += amp * fall * std::sin(phase + 3 * v);
    p.y += amp * fall * std::cos(phase * 1.3f + 2 * u);
  }
  return out;
}

}  // namespace feri::test
