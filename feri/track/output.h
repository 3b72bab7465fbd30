// The tracker's output files besides the FAPs: the --curves JSON and the --debug overlay.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "feri/track/track.h"

namespace feri {

// The --curves JSON document (format "feri-curves", version 1: the writer in output.cpp).
std::string curves_json(const Track& track);
// Draws landmarks (dots) and curves (polylines) onto a frame.
void draw_overlay(cv::Mat& bgr, const TrackedFrame& f);

}  // namespace feri
