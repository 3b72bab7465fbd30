// The measures of the wrinkle model: how well a prediction correlates with the truth, and
// how close a render comes to the real frame in the wrinkle region.
#pragma once

#include <Eigen/Dense>
#include <opencv2/core.hpp>

namespace feri {

// Pearson correlation of two equally long vectors.
double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b);

// Mean SSIM (Gaussian window 11, sigma 1.5, on luminance 0..255) over the mask's pixels, of
// two 8-bit single-channel images.
double masked_ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);
// PSNR in dB over the mask's pixels (0 for an empty mask, 99 for identical pixels).
double masked_psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

}  // namespace feri
