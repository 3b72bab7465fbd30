// The pixels a face is fitted on and animated from: a still image, or one frame of a video
// (face models fitted on a video record the frame, Photo::frame).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "render/face_model.h"

namespace feri::render {

// Frame `frame` (0-based) of a video, CV_8UC3; VideoError naming the file past its end.
cv::Mat read_video_frame(const std::string& path, int64_t frame);
// The face model's photo: its still image, or its frame of the video.
cv::Mat read_photo(const Photo& photo);

}  // namespace feri::render
