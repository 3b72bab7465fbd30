// The thin-plate spline's radial kernel, shared by the deformer (render/deform.cpp) and the
// wrinkle model's alignment (feri/ratio_image.cpp). Each solves its own system: they differ
// in controls, scale and regularisation, not in the kernel.
#pragma once

#include <cmath>

namespace feri::render {

// U(r) = r^2 log r, from the offset (dx, dy), written as r^2 log(r^2) / 2; 0 at r = 0. In the
// precision of T (float or double).
template <typename T>
inline T tps_kernel(T dx, T dy) {
  const T r2 = dx * dx + dy * dy;
  return r2 > 0 ? T(0.5) * r2 * std::log(r2) : T(0);
}

}  // namespace feri::render
