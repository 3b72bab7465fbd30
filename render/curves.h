// The seven closed edge curves of the FERI method, one row per curve: every per-curve array
// (CurvePoints, the tracker's samples, the masks, the overlays) follows this order, and face
// model files and the curves JSON name the curves by these names. Left and right are the
// face's own; the outline is the jaw line closed over the forehead.
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace feri::render {

struct CurveInfo {
  const char* name;
  int samples;                     // points the tracker samples along it, evenly by arc length
  std::array<uint8_t, 3> colour;   // debug overlays, BGR
  bool feature_region;             // inside is a feature region (S); the outline bounds the face (F)
};

inline constexpr int kNumCurves = 7;
inline constexpr std::array<CurveInfo, kNumCurves> kCurves = {{
    {"outline", 64, {255, 255, 0}, false},
    {"brow_left", 20, {0, 200, 255}, true},
    {"brow_right", 20, {0, 200, 255}, true},
    {"eye_left", 24, {255, 0, 255}, true},
    {"eye_right", 24, {255, 0, 255}, true},
    {"nose", 28, {0, 255, 255}, true},
    {"mouth", 40, {0, 128, 255}, true},
}};

// The curves' names alone, in the table's order.
inline constexpr std::array<const char*, kNumCurves> kCurveNames = [] {
  std::array<const char*, kNumCurves> names{};
  for (int c = 0; c < kNumCurves; ++c) names[size_t(c)] = kCurves[size_t(c)].name;
  return names;
}();

inline cv::Scalar curve_colour(int c) {
  const auto& bgr = kCurves[size_t(c)].colour;
  return {double(bgr[0]), double(bgr[1]), double(bgr[2])};
}

// Points along each curve (image or canonical pixels), in the table's order.
using CurvePoints = std::array<std::vector<cv::Point2f>, kNumCurves>;

}  // namespace feri::render
