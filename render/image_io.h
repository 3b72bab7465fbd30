// Reading photos: anything OpenImageIO reads (JPEG, PNG, TIFF, ...; 8/16-bit/float; grey,
// RGB, RGBA, CMYK), turned upright by its EXIF orientation, as an OpenCV matrix.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <stdexcept>

namespace feri::render {

// An image that cannot be read: the message names the file and the reason.
struct ImageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Whether the file is a still image: its name has a still-image extension (.jpg, .png, ...;
// a damaged one is then refused as an image), or a still-image reader of OpenImageIO takes
// its content. Videos are not: they go through VideoReader.
bool is_still_image(const std::filesystem::path& path);

// 8-bit BGR (CV_8UC3), upright. Transparent pixels come composited over black (OpenImageIO's
// associated alpha) and the alpha channel is dropped; grey is replicated.
cv::Mat read_image_bgr8(const std::filesystem::path& path);
// 32-bit float BGR in [0, 1] (CV_32FC3), upright; high bit depths keep their precision.
cv::Mat read_image_bgr32f(const std::filesystem::path& path);

}  // namespace feri::render
