// The measures of the wrinkle model, and its evaluation on held-out frames of a performer
// video (what `feri eval` runs): the performer's neutral frame rendered with each frame's
// tracked FAPs, with and without the wrinkle model, against the real frame stabilised to
// the neutral pose, in the wrinkle region.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/landmarks.h"

namespace feri {

// Pearson correlation of two equally long vectors.
double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b);

// Mean SSIM (Gaussian window 11, sigma 1.5, on luminance 0..255) over the mask's pixels, of
// two 8-bit single-channel images.
double masked_ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);
// PSNR in dB over the mask's pixels (0 for an empty mask, 99 for identical pixels).
double masked_psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

// One frame's scores: geometry only, and with the wrinkles.
struct FrameScore {
  int64_t frame = 0;
  double ssim_geometry = 0, ssim_wrinkles = 0, psnr_geometry = 0, psnr_wrinkles = 0;
};

struct EvalOptions {
  int64_t first = 950, end = -1;  // held-out frames [first, end); end < 0: to the end of the video
  int every = 1;                  // every Nth frame
  WrinkleOptions wrinkles;        // the wrinkle layer as `feri render --feri` draws it
  int samples = 4;                // frames passed to on_sample, spread evenly over the range
  std::function<void(int64_t done, int64_t total)> track_progress, progress;
  std::function<void()> on_start;  // tracked and fitted: the frames are compared next
  // A sampled frame: its scores and the stabilised real frame, the render without and with
  // the wrinkles (BGR, the video's size).
  std::function<void(const FrameScore&, const cv::Mat& real, const cv::Mat& geometry, const cv::Mat& wrinkles)> on_sample;
};

struct Evaluation {
  int frames = 0;  // frames compared
  int better = 0;  // of which the wrinkles raised the SSIM
  FrameScore mean;
};

// Throws std::runtime_error subclasses naming the video on bad input, and when no frame of
// the range has a face.
Evaluation evaluate(const std::string& video, std::shared_ptr<const WrinkleModel> model,
                    const render::LandmarkDetector& detector, const EvalOptions& options);

}  // namespace feri
