#include "render/photo.h"

#include "render/image_io.h"
#include "render/video.h"

namespace feri::render {

cv::Mat read_video_frame(const std::string& path, int64_t frame) {
  VideoReader reader(path);
  cv::Mat bgr;
  for (int64_t i = 0; i <= frame; ++i)
    if (!reader.read(bgr))
      throw VideoError(path + ": frame " + std::to_string(frame) + " is past the end of the video (" +
                       std::to_string(i) + " frames)");
  return bgr;
}

cv::Mat read_photo(const Photo& photo) {
  if (photo.frame < 0) return read_image_bgr8(photo.path);
  return read_video_frame(photo.path.string(), photo.frame);
}

}  // namespace feri::render
