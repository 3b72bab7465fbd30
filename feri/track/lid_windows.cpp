#include "feri/track/lid_windows.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "feri/track/landmark_geometry.h"
#include "render/landmarks.h"

namespace feri {
namespace {

using landmark_geometry::norm;

constexpr int kUpperLids[] = {37, 38, 43, 44};
constexpr int kLowerLids[] = {40, 41, 46, 47};

// The unit vector down the face: across the line through the outer eye corners.
cv::Point2f face_down(std::span<const cv::Point2f> l) {
  const cv::Point2f e = l[45] - l[36];
  const double len = norm(e);
  return len > 0 ? cv::Point2f(-e.y, e.x) * float(1 / len) : cv::Point2f(0, 0);
}

}  // namespace

bool is_upper_lid(size_t i) { return landmark_geometry::is_in(kUpperLids, i); }

std::vector<cv::Point2f> lid_window_shifts(std::span<const cv::Point2f> l, int window) {
  std::vector<cv::Point2f> s(l.size(), cv::Point2f(0, 0));
  if (l.size() != size_t(render::kNumLandmarks)) return s;
  const cv::Point2f down = face_down(l) * (0.5f * float(window));
  for (int i : kLowerLids) s[size_t(i)] = down;
  for (int i : kUpperLids) s[size_t(i)] = -down;
  return s;
}

std::vector<float> lid_window_heights(const cv::Mat& grey, std::span<const cv::Point2f> l, int window) {
  std::vector<float> h(l.size(), 0.f);
  if (l.size() != size_t(render::kNumLandmarks) || grey.empty()) return h;
  const std::vector<cv::Point2f> shift = lid_window_shifts(l, window);
  const cv::Point2f up = -face_down(l);
  auto at = [&](cv::Point2f p) {
    cv::Mat px;
    cv::getRectSubPix(grey, {1, 1}, p, px, CV_32F);
    return double(px.at<float>(0, 0));
  };
  const int r = window / 2;
  for (int i : kUpperLids) {
    const cv::Point2f c = l[size_t(i)] + shift[size_t(i)];
    double sw = 0, swh = 0;
    for (int y = -r; y <= r; ++y)
      for (int x = -r; x <= r; ++x) {
        const cv::Point2f p = c + cv::Point2f(float(x), float(y));  // the window is the image's axes
        const double g = at(p + up * 0.5f) - at(p - up * 0.5f);
        sw += g * g, swh += g * g * double((p - l[size_t(i)]).dot(up));
      }
    h[size_t(i)] = sw > 0 ? float(swh / sw) : 0.5f * float(window);
  }
  return h;
}

std::vector<cv::Point2f> brow_lifts(std::span<const cv::Point2f> a, std::span<const cv::Point2f> b,
                                    std::span<const uchar> ok, std::span<const float> heights, int window) {
  std::vector<cv::Point2f> lift(a.size(), cv::Point2f(0, 0));
  if (a.size() != size_t(render::kNumLandmarks) || b.size() != a.size() || heights.size() != a.size()) return lift;
  const cv::Point2f down = face_down(a), along(down.y, -down.x);
  auto tracked = [&](size_t i) { return ok.empty() || ok[i]; };
  for (int i : kUpperLids) {
    // The brow's two landmarks either side of the lid point along the eye line, and the
    // eye's corners.
    const bool right = i < 42;
    const size_t first = right ? 17 : 22, c0 = right ? 36 : 42, c1 = right ? 39 : 45;
    const float x = a[size_t(i)].dot(along);
    size_t b0 = first;
    while (b0 < first + 3 && a[b0 + 1].dot(along) < x) ++b0;
    const size_t b1 = b0 + 1;
    if (!tracked(b0) || !tracked(b1) || !tracked(c0) || !tracked(c1)) continue;
    const float x0 = a[b0].dot(along), x1 = a[b1].dot(along);
    const float w = x1 > x0 ? std::clamp((x - x0) / (x1 - x0), 0.f, 1.f) : 0.5f;
    const cv::Point2f brow = a[b0] * (1 - w) + a[b1] * w;
    const cv::Point2f brow_motion = (b[b0] - a[b0]) * (1 - w) + (b[b1] - a[b1]) * w;
    const cv::Point2f eye_motion = (b[c0] - a[c0] + b[c1] - a[c1]) * 0.5f;
    const float below = (a[size_t(i)] - brow).dot(down);  // the lid point's distance below the brow
    if (below <= float(window)) continue;
    lift[size_t(i)] = (brow_motion - eye_motion) * (heights[size_t(i)] / below);
  }
  return lift;
}

}  // namespace feri
