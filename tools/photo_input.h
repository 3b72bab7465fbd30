// The photo of `fit` and `render --photo`: a still image (OpenImageIO's still-image readers)
// or one frame of a video (render::VideoReader): frame N, or "auto", the tracker's
// neutral-frame rule (feri::choose_neutral_frame over the whole video). "-" is standard
// input, copied once (tools/input_file.h) into a file that lives as long as the process.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri::tools {

struct PhotoInput {
  cv::Mat bgr;         // CV_8UC3, upright
  render::Photo photo; // path (absolute), hash, and the video frame (-1 for a still image)
};

// `frame`: "" or "auto" for the neutral frame of a video, or a frame number (a still image
// ignores it, so one option serves a mix of photos and videos). Errors name the file.
PhotoInput read_photo_input(const std::string& path, const std::string& frame, const render::LandmarkDetector& detector);

}  // namespace feri::tools
