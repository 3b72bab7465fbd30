// Face detection (dlib's HOG detector) and dlib's 68-point shape predictor.
// The 100 MB predictor loads once per LandmarkDetector; reuse one for many photos.
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "render/face_model.h"  // kNumLandmarks, image_to_face()

namespace feri::render {

struct DetectedFace {
  cv::Rect box;          // image pixels
  double score = 0;      // detector confidence
};

// The box HOG puts around a frontal face with these 68 landmarks (image pixels): where
// landmarks() and stable_landmarks() can start when the face's landmarks are already
// known, without a detection.
cv::Rect face_box(std::span<const cv::Point2f> landmarks);

class LandmarkDetector {
 public:
  // Loads the shape predictor (default: feri::data::require(Item::DlibLandmarks)).
  // Throws std::runtime_error naming the file when it cannot be loaded.
  explicit LandmarkDetector(const std::filesystem::path& predictor = {});
  ~LandmarkDetector();
  LandmarkDetector(LandmarkDetector&&) noexcept;
  LandmarkDetector& operator=(LandmarkDetector&&) noexcept;

  // Faces in an 8-bit BGR image, largest first. When none is found at full size, photos
  // under a megapixel are searched again upsampled, so faces down to ~40 px are found.
  std::vector<DetectedFace> detect(const cv::Mat& bgr) const;
  // The 68 iBUG landmarks of the face in `box`, image pixels.
  std::vector<cv::Point2f> landmarks(const cv::Mat& bgr, const cv::Rect& box) const;
  // The 68 landmarks, starting from the face in `box`, but made to follow the face rather
  // than the box: the predictor is re-run on the face resampled into a canonical frame
  // that its own landmarks define, until they stop moving. dlib's answer otherwise jumps
  // with where HOG's box lands and is rounded to whole pixels.
  std::vector<cv::Point2f> stable_landmarks(const cv::Mat& bgr, const cv::Rect& box) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace feri::render
