// The outputs of `feri eval` besides its terminal table: every frame's scores as a TSV or
// JSON table, and their curves over the frames as a picture.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "feri/wrinkle/evaluate.h"

namespace feri::tools {

// One row per frame and a last "mean" row; JSON (an object with "frames" and "mean") when
// the path ends in .json, TSV otherwise. NaN (no landmarks) is written as an empty TSV cell
// or JSON null. Written atomically.
void write_eval_table(const std::string& path, const Evaluation& ev);
// Panels over the frame number: landmark distance (% IOD), wrinkle-region SSIM without and
// with the wrinkles, face-region SSIM; each with its mean as a dashed line (BGR).
cv::Mat eval_plot(const Evaluation& ev, const std::string& title);

}  // namespace feri::tools
