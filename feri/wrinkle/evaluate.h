// The measures of the wrinkle model, and the self-reenactment evaluation on held-out frames
// of a performer video (what `feri eval` runs): the performer's neutral frame animated by
// each frame's tracked FAPs, with and without the wrinkle model, against the real frame.
// FAPs carry no translation, so each real frame is first aligned to its render by the
// similarity of the stable landmarks (dlib on both).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <vector>

#include "feri/track/tracker.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/landmarks.h"
#include "render/similarity.h"

namespace feri {

// Pearson correlation of two equally long vectors.
double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b);

// Mean SSIM (Gaussian window 11, sigma 1.5, on luminance 0..255) over the mask's pixels, of
// two 8-bit single-channel images.
double masked_ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);
// PSNR in dB over the mask's pixels (0 for an empty mask, 99 for identical pixels).
double masked_psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);
// Mean absolute difference over the mask's pixels (0 for an empty mask).
double masked_l1(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask);

// A real frame aligned to its render: the similarity of the rigid landmarks, dlib on both.
// dlib's landmarks start from boxes around landmarks already known (the tracker's in the
// real frame, the mesh's in the render) instead of from the face detector's: the stable
// landmarks (LandmarkDetector::stable_landmarks) follow the face, not the box, so the box
// needs only to be about right, and the detection, a full-frame search, is saved.
struct RenderAlignment {
  render::Similarity similarity;
  std::vector<cv::Point2f> real, render;  // dlib's landmarks of each
};
RenderAlignment align_to_render(const render::LandmarkDetector& detector, const cv::Mat& real, const cv::Mat& render,
                                std::span<const cv::Point2f> real_known, std::span<const cv::Point2f> render_known);

// The parts of the face the landmark distance is also given for (iBUG index ranges), so a
// mean can be read as where the render and the real frame part.
struct LandmarkRegion {
  const char* name;
  int first, last;
};
inline constexpr LandmarkRegion kLandmarkRegions[] = {
    {"outline", 0, 16}, {"brows", 17, 26}, {"nose", 27, 35}, {"eyes", 36, 47}, {"mouth", 48, 67}};
inline constexpr size_t kNumLandmarkRegions = std::size(kLandmarkRegions);

// One frame's scores. Luminance 0..255 throughout. The face region is inside the render's
// face outline, the wrinkle region that minus the brows, eyes, nose and mouth.
struct FrameScore {
  int64_t frame = 0;
  // Mean distance of the 68 landmarks, real (aligned) to rendered, in % of the rendered
  // inter-ocular distance; NaN when there are no landmarks.
  double landmarks = 0;
  std::array<double, kNumLandmarkRegions> landmark_regions{};  // the same, by kLandmarkRegions
  double face_ssim = 0, face_psnr = 0, face_l1 = 0;  // the render with the wrinkles, face region
  double ssim_geometry = 0, ssim_wrinkles = 0, psnr_geometry = 0, psnr_wrinkles = 0;  // wrinkle region
};

// Which ratio image the wrinkled render gets: the model's prediction from the FAPs, or, as
// oracles that bound what the method can reach, the real frame's own FERI (extracted as in
// training) or its projection on the model's Eigen FERIs.
enum class EvalRatios { Predicted, Projected, Real };

struct EvalOptions {
  int64_t first = 950, end = -1;  // held-out frames [first, end); end < 0: to the end of the video
  int every = 1;                  // every Nth frame
  WrinkleOptions wrinkles;        // the wrinkle layer as `feri render --feri` draws it
  // Render the head rotation FAPs too (false: every frame in the neutral pose, the real one
  // aligned to it by the similarity alone).
  bool pose = true;
  double pose_tolerance = TrackOptions{}.pose_tolerance;  // the tracking's (TrackOptions::pose_tolerance)
  EvalRatios ratios = EvalRatios::Predicted;
  int samples = 4;                // frames passed to on_sample, spread evenly over the range
  std::function<void(int64_t done, int64_t total)> track_progress, progress;
  std::function<void()> on_start;  // tracked and fitted: the frames are compared next
  // A sampled frame: its scores and the aligned real frame, the render without and with
  // the wrinkles (BGR, the video's size).
  std::function<void(const FrameScore&, const cv::Mat& real, const cv::Mat& geometry, const cv::Mat& wrinkles)> on_sample;
};

struct Evaluation {
  std::vector<FrameScore> scores;  // every compared frame, in order
  int better = 0;                  // frames where the wrinkles raised the wrinkle-region SSIM
  int landmark_frames = 0;         // frames with landmarks on both (the landmark mean's count)
  FrameScore mean;                 // frame -1; landmarks NaN when no frame had them
  int frames() const { return int(scores.size()); }
};

// Throws std::runtime_error subclasses naming the video on bad input, and when no frame of
// the range has a face.
Evaluation evaluate(const std::string& video, std::shared_ptr<const WrinkleModel> model,
                    const render::LandmarkDetector& detector, const EvalOptions& options);

}  // namespace feri
