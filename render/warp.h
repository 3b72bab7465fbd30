// The piecewise-affine warper: inverse mapping of every output pixel through a deformed
// triangle mesh.
//
// Each destination triangle (the mesh at its deformed vertex positions) is rasterised;
// every pixel centre inside it is mapped back by that triangle's affine map to the source
// image (the mesh at its rest positions) and sampled bilinearly. Rules:
//  - Pixel centres are at integer coordinates (pixel (x, y) is the point (x, y)), as in
//    cv::warpAffine and cv::remap.
//  - Vertices are snapped to 1/256 pixel and coverage is decided in exact integer
//    arithmetic with a top-left fill rule, so a pixel on an edge shared by two triangles
//    belongs to exactly one of them: no seams, no double coverage.
//  - Pixels outside every destination triangle copy the source pixel.
//  - Source coordinates are quantised to 1/32 pixel and the four bilinear weights sum to
//    exactly 1 in fixed point, as in OpenCV's INTER_LINEAR: a constant-colour image stays
//    exactly constant under any deformation; a global affine map agrees with
//    cv::warpAffine(..., INTER_LINEAR, BORDER_REPLICATE). Samples outside the source
//    image use the nearest edge pixel (replicate).
//  - Triangles whose three vertices did not move are skipped (their pixels are the source
//    pixels already): only the region that moves costs time.
//  - Where the deformed mesh folds over itself, the triangle later in the list wins.
// Multithreaded by row bands on a small persistent pool.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace feri::render {

class TaskPool;  // render/task_pool.h

using Tri = std::array<int, 3>;  // vertex indices

class Warper {
 public:
  // How pixels are sampled: kBest on the fastest path the CPU has (AVX2, else SSE2). The
  // others are for tests, which check that every path gives the scalar path's pixels.
  enum class Path { kScalar, kSse2, kBest };
  // threads: worker count including the calling thread; 0 = std::thread::hardware_concurrency().
  explicit Warper(int threads = 0, Path path = Path::kBest);
  ~Warper();
  Warper(const Warper&) = delete;
  Warper& operator=(const Warper&) = delete;

  // Warps `src` (CV_8UC3) into `dst` (reallocated to src's size and type if needed; must not
  // share memory with src). src_pts are the vertices in the source image, dst_pts the same
  // vertices deformed; triangles index both. Throws std::invalid_argument on a wrong type,
  // mismatched vertex counts or an index out of range.
  void warp(const cv::Mat& src, std::span<const cv::Point2f> src_pts, std::span<const cv::Point2f> dst_pts,
            std::span<const Tri> triangles, cv::Mat& dst);

  int threads() const;

  // Statistics of the last warp() call.
  struct Stats {
    int triangles_warped = 0;   // triangles that moved and were rasterised
    int64_t pixels_warped = 0;  // pixels written by inverse mapping
  };
  Stats last_stats() const { return stats_; }

 private:
  std::unique_ptr<TaskPool> pool_;
  Path path_;
  Stats stats_;
};

// How many destination triangles own each pixel (CV_8U, saturating), by the same
// rasteriser and fill rule as Warper::warp (moved or not). For tests and debugging.
cv::Mat coverage(std::span<const cv::Point2f> pts, std::span<const Tri> triangles, cv::Size size);

// One-shot convenience wrapper (creates a Warper each call; keep a Warper for video).
cv::Mat warp_mesh(const cv::Mat& src, std::span<const cv::Point2f> src_pts, std::span<const cv::Point2f> dst_pts,
                  std::span<const Tri> triangles);

}  // namespace feri::render
