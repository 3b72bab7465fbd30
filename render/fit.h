// Fitting the mesh template to a photo: detect the face, dlib's 68 landmarks, place the
// template by an affine map, refine every vertex with Ceres (robust landmark
// residuals, image-edge residuals on the contours, symmetry and Laplacian smoothness
// priors), refine the pupils as dark discs, then the feature points and the FAPU.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>

#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri::render {

struct FitOptions {
  std::optional<int> face;   // pick this face (0-based, largest first) when several are found
  bool largest = false;      // pick the largest when several are found
  bool refine = true;        // false: affine placement only (for tests and comparisons)
  // false: dlib's landmarks for HOG's box alone (faster, but they jump by pixels with
  // where the box lands; for comparisons). See LandmarkDetector::stable_landmarks.
  bool stable_landmarks = true;
};

// A photo that cannot be fitted (no face, several faces, too small): names the file.
struct FitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Fits a face in an already loaded 8-bit BGR image; `photo` fills FaceModel::photo.
FaceModel fit_face(const cv::Mat& bgr, const Photo& photo, const LandmarkDetector& detector,
                   const FitOptions& options = {});
// Reads the file (image_io), hashes it and fits.
FaceModel fit_photo(const std::filesystem::path& path, const LandmarkDetector& detector,
                    const FitOptions& options = {});

// The photo with the mesh, the labelled feature points and the seven curves drawn on it.
cv::Mat draw_fit_overlay(const cv::Mat& bgr, const FaceModel& m);

}  // namespace feri::render
