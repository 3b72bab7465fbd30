// The wrinkle model: what `feri train` learns from a performer video and `feri render
// --feri` applies to any face: Eigen FERIs (PCA of the ratio images) and one SVR per
// component from the FAPs to the component's coefficient. Its file is model_file.h.
#pragma once

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/wrinkle/ratio_image.h"
#include "feri/wrinkle/svr.h"
#include "render/warp.h"

namespace feri {

constexpr int kWrinkleModelVersion = 1;
// The revision of the ratio-image extraction (feri/wrinkle/ratio_image.h) a model was
// trained with (spec/feri-model.md): a cached default model of another revision is trained
// again, because its ratio images no longer match what the extraction produces.
constexpr int kFeriExtraction = 4;

// A model file that cannot be used: names the file and what is wrong.
struct ModelError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct WrinkleModelInfo {
  std::string source;              // the performer video (file name)
  int64_t first_frame = 0, end_frame = 0;  // the training frames [first, end)
  int64_t reference_frame = 0;     // the neutral frame
  int frames = 0;                  // frames used (with a face)
  int components = 0;
  double explained = 0;            // fraction of the FERI variance the components keep
  double cv_rmse = 0;              // cross-validated SVR error, RMS over components (coefficient units)
  double cv_relative = 0;          // the same over the RMS coefficient deviation
  double pca_rmse_feri = 0;        // PCA reconstruction RMS (ratio units) of the training FERIs
  double pca_rmse_eri = 0;         // the same for the rigid ERI baseline at the same k (0: not measured)
  // How the FERIs were aligned: "render" (through the render of each frame's FAPs,
  // TrainOptions::render_mesh), "curves" or "none" (RatioOptions::align).
  std::string alignment = "curves";
  int extraction = kFeriExtraction;  // the ratio-image extraction's revision (spec/feri-model.md)
  double seconds = 0;              // training wall time after tracking
  std::string created;             // ISO 8601 UTC
};

struct WrinkleModel {
  cv::Size canonical{kCanonicalWidth, kCanonicalHeight};
  std::vector<cv::Point2f> mesh;        // canonical mesh (template topology)
  std::vector<render::Tri> triangles;   // the template's skin triangles (used to map R)
  std::vector<int> pixels;              // canonical pixels (y * width + x) of the FERI vector: W of the reference
  Eigen::VectorXf mean;                 // pixels.size()
  Eigen::MatrixXf basis;                // pixels.size() x components
  Eigen::VectorXf variances;            // components
  FapNormaliser norm;
  SvrBank svr;
  WrinkleModelInfo info;

  int components() const { return int(basis.cols()); }
  // Eigen FERI coefficients predicted from a resolved, FAP 1/2-expanded frame.
  void coefficients(const fap::Frame& expanded, float* out, std::vector<float>& scratch) const;
  // R on the canonical image (CV_32F; 1 outside the vector's pixels).
  void rebuild(const float* coefficients, cv::Mat& R) const;
  cv::Mat predict_ratio(const fap::Frame& expanded) const;
  // A FERI image (canonical) as the model's vector / back.
  Eigen::VectorXf vectorise(const cv::Mat& R) const;
};

}  // namespace feri
