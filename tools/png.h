// PNG encoding with libpng, for the light `feri` binary (OpenCV's imgcodecs would pull in
// GDAL, DCMTK and a hundred more libraries at start-up).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace feri::tools {

// 8-bit BGR image to PNG bytes; throws std::runtime_error on failure.
std::vector<uint8_t> encode_png(const cv::Mat& bgr);

}  // namespace feri::tools
