// The default face and its photo, each loaded once per test program: what the render and
// deformation tests draw on.
#pragma once

#include <opencv2/core.hpp>

#include "render/default_face.h"
#include "render/image_io.h"

namespace feri::render::fixtures {

inline const FaceModel& face() {
  static const FaceModel m = default_face();
  return m;
}

inline const cv::Mat& photo() {
  static const cv::Mat p = read_image_bgr8(face().photo.path);
  return p;
}

}  // namespace feri::render::fixtures
