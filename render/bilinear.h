// The bilinear sampler every module uses: pixel centres at integers, coordinates clamped to
// the image (its border replicated), the same arithmetic for every pixel type. The fast
// paths that must agree with it (feri/wrinkle_layer.cpp's vector loops, render/warp.cpp's
// fixed-point loop) are tested against it.
#pragma once

#include <algorithm>
#include <opencv2/core.hpp>

namespace feri::render {

// What a sample of a T image is computed and returned in: float for CV_32F, cv::Vec3f for
// CV_32FC3 and for CV_8UC3 (cv::Vec3b(sample) rounds it back, saturating).
template <typename T>
struct BilinearValue {
  using type = T;
};
template <>
struct BilinearValue<cv::Vec3b> {
  using type = cv::Vec3f;
};

// The sample of img (of pixels T) at (u, v).
template <typename T = float>
inline typename BilinearValue<T>::type sample_bilinear(const cv::Mat& img, float u, float v) {
  using V = typename BilinearValue<T>::type;
  const float mu = float(img.cols - 1), mv = float(img.rows - 1);
  u = u < 0 ? 0 : (u > mu ? mu : u);
  v = v < 0 ? 0 : (v > mv ? mv : v);
  int x0 = int(u), y0 = int(v);
  if (x0 >= img.cols - 1) x0 = img.cols - 2;
  if (y0 >= img.rows - 1) y0 = img.rows - 2;
  if (x0 < 0) x0 = 0;
  if (y0 < 0) y0 = 0;
  const float fx = u - float(x0), fy = v - float(y0);
  const T* r0 = img.ptr<T>(y0);
  const T* r1 = img.ptr<T>(std::min(y0 + 1, img.rows - 1));
  const int x1 = std::min(x0 + 1, img.cols - 1);
  const V a = V(r0[x0]) + fx * (V(r0[x1]) - V(r0[x0]));
  const V b = V(r1[x0]) + fx * (V(r1[x1]) - V(r1[x0]));
  return a + fy * (b - a);
}

}  // namespace feri::render
