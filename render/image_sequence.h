// The frame-sequence writers of render/video.h's kinds table: numbered PNG files (exr false)
// or half-float EXR files, through OpenImageIO. Internal to render/.
#pragma once

#include <memory>
#include <string>

#include "render/video.h"

namespace feri::render {

std::unique_ptr<VideoWriter> open_image_sequence(const std::string& path, cv::Size size, const VideoOptions& options,
                                                 bool exr);

}  // namespace feri::render
