#include "render/similarity.h"

namespace feri::render {
namespace {

template <class P>
Similarity fit(std::span<const P> src, std::span<const P> dst, std::span<const int> idx) {
  const size_t n = idx.empty() ? src.size() : idx.size();
  Similarity s;
  if (n == 0) return s;
  auto at = [&](std::span<const P> v, size_t k) { return cv::Point2d(v[idx.empty() ? k : size_t(idx[k])]); };
  cv::Point2d ms, md;
  for (size_t k = 0; k < n; ++k) ms += at(src, k), md += at(dst, k);
  ms /= double(n), md /= double(n);
  double num_a = 0, num_b = 0, den = 0;
  for (size_t k = 0; k < n; ++k) {
    const cv::Point2d p = at(src, k) - ms, q = at(dst, k) - md;
    num_a += p.x * q.x + p.y * q.y;
    num_b += p.x * q.y - p.y * q.x;
    den += p.dot(p);
  }
  if (den > 0) s.a = num_a / den, s.b = num_b / den;
  s.tx = md.x - (s.a * ms.x - s.b * ms.y);
  s.ty = md.y - (s.b * ms.x + s.a * ms.y);
  return s;
}

}  // namespace

Similarity fit_similarity(std::span<const cv::Point2f> src, std::span<const cv::Point2f> dst, std::span<const int> idx) {
  return fit(src, dst, idx);
}

Similarity fit_similarity(std::span<const cv::Point2d> src, std::span<const cv::Point2d> dst, std::span<const int> idx) {
  return fit(src, dst, idx);
}

}  // namespace feri::render
