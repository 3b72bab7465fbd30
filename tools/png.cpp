#include "tools/png.h"

#include <png.h>

#include <stdexcept>
#include <string>

namespace feri::tools {

std::vector<uint8_t> encode_png(const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3) throw std::runtime_error("encode_png: expected an 8-bit BGR image");
  cv::Mat img = bgr.isContinuous() ? bgr : bgr.clone();
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  im.width = png_uint_32(img.cols);
  im.height = png_uint_32(img.rows);
  im.format = PNG_FORMAT_BGR;
  png_alloc_size_t size = 0;
  if (!png_image_write_get_memory_size(im, size, 0, img.data, 0, nullptr))
    throw std::runtime_error(std::string("PNG encoding failed: ") + im.message);
  std::vector<uint8_t> out(size);
  if (!png_image_write_to_memory(&im, out.data(), &size, 0, img.data, 0, nullptr))
    throw std::runtime_error(std::string("PNG encoding failed: ") + im.message);
  out.resize(size);
  return out;
}

}  // namespace feri::tools
